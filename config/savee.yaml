# Real SAVEE speaker DC (registration needed; never shipped): the paper's experiment. Only
# what differs from the default config/config.yaml, which Snakemake reads first and this file
# is merged over (`snakemake --configfile config/savee.yaml`). Set corpus.root to the
# unpacked download (in a copy of this file), add the landmark annotations and phone labels
# or transcripts (README, "Real SAVEE"). Every other setting (media: 60 fps, 44.1 kHz as
# SAVEE's; the AAM on 5,400 annotated frames; the networks; the evaluation) is the
# default's. Keys: config/README.md.
corpus:
  name: savee_DC
  kind: savee
  root: /path/to/SAVEE
  speaker: DC
  transcripts: ""
  phone_labels: PhoneLabels
