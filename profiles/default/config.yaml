# Local runs: `snakemake --workflow-profile profiles/default` (the Makefile uses it).
cores: 2
rerun-incomplete: true
show-failed-logs: true
printshellcmds: true
keep-going: false
latency-wait: 5
# The ILP scheduler spends seconds per decision on a DAG of ~600 jobs; greedy is as good here.
scheduler: greedy
