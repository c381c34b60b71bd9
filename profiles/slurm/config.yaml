# Snakemake workflow profile for SLURM clusters:
#   snakemake --workflow-profile profiles/slurm --configfile config/<name>.yaml
# Needs snakemake-executor-plugin-slurm==2.6.1 next to Snakemake 9.27.1 (README, "Running on a cluster").
# Site settings come from environment variables, so nothing here needs editing:
#   TALKINGHEAD_SLURM_PARTITION      partition for every job (empty: the cluster's default)
#   TALKINGHEAD_SLURM_ACCOUNT        account to charge (empty: the plugin guesses or omits it)
#   TALKINGHEAD_SLURM_GPU_PARTITION  partition for train_network (empty: the one above)
#   TALKINGHEAD_SLURM_GPUS           GPUs for train_network (default 0: train on CPU)
# For anything else, copy this folder and edit the copy.

executor: slurm
jobs: 100
# The most cores one job, or one group of grouped jobs, may ask for. It also caps every rule's
# threads. Set it to the cores of one node (on the command line: --cores N).
cores: 8
latency-wait: 60
# The ILP scheduler spends seconds per decision on the full DAG (and is passed on to every job);
# greedy is as good here.
scheduler: greedy
# at most 100 submissions per 10 s, and a job-selection pass every 10 s rather than every
# second (each pass stats every input of every ready job; see profiles/default)
max-jobs-per-timespan: "100/10s"
rerun-incomplete: true
printshellcmds: true

# Job status: squeue works without SLURM accounting (slurmdbd); the plugin switches to sacct by
# itself when the cluster's MinJobAge is too short for squeue (under 3x the delay below).
slurm-status-command: squeue
slurm-init-seconds-before-status-checks: 5
# One log per SLURM job under .snakemake/slurm_logs/, kept also for jobs that succeed.
slurm-keep-successful-logs: true

default-resources:
  mem_mb: 2000
  runtime: 30  # minutes
  slurm_partition: "__import__('os').environ.get('TALKINGHEAD_SLURM_PARTITION', '')"
  slurm_account: "__import__('os').environ.get('TALKINGHEAD_SLURM_ACCOUNT', '')"

# Per-rule needs. The rules declare their own threads, mem_mb (-> sbatch --mem) and runtime
# (minutes, -> sbatch -t); threads reach sbatch as --cpus-per-task. Only what a cluster needs on
# top of that is set here. Examples of more, if a site needs them:
#   set-threads:   {train_network: 4}
#   set-resources: {build_aam: {mem_mb: 16000, runtime: 120}}
set-resources:
  train_network:
    gpu: "int(__import__('os').environ.get('TALKINGHEAD_SLURM_GPUS', '0'))"
    slurm_partition: "__import__('os').environ.get('TALKINGHEAD_SLURM_GPU_PARTITION') or __import__('os').environ.get('TALKINGHEAD_SLURM_PARTITION', '')"

# The per-clip stages already run a group of clips per job (config jobs.clips_per_job; set it
# lower on a cluster to run more jobs side by side). The forced aligner (SAVEE without phone
# labels) still runs per clip: up to 20 of its jobs go to SLURM in one submission, run side by
# side within it, at most `cores` at a time.
groups:
  align_phones: align_phones
group-components:
  align_phones: 20
