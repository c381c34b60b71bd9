# The default run on automatic landmarks only (issue 25 item 1; docs/automatic-landmarks.md):
#   snakemake --cores 2 --configfile config/config.yaml config/automatic.yaml
# (merged over the default config). keep_manual: false, because the default corpus ships
# (simulated) hand annotations of every frame the AAM uses, which would otherwise win.
landmarks:
  source: automatic
  keep_manual: false
