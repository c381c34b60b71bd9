# Local runs: `snakemake --workflow-profile profiles/default` (the Makefile uses it).
cores: 2
rerun-incomplete: true
show-failed-logs: true
printshellcmds: true
keep-going: false
latency-wait: 5
# The ILP scheduler spends seconds per decision on a DAG of ~600 jobs; greedy is as good here.
scheduler: greedy
# Snakemake re-runs its job selection every time-span of this limit (default 100/1s) even when
# no job has finished; each pass stats every input of every ready job (a training job has ~240),
# which took 40 % of a core away from the jobs on 2 cores. A job finishing still starts the
# next at once; the limit itself (1000 starts per 10 s) never binds here.
max-jobs-per-timespan: "1000/10s"
