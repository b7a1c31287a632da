# Snakemake 7.21 profile: every job of workflow/Snakefile through Slurm's sbatch, with the memory
# and time the Snakefile derives from the mesh size (resources mem_mb, runtime in minutes) and its
# threads as CPUs. Use: snakemake -s workflow/Snakefile --profile workflow/slurm [--config ...]
# Status is read with scontrol (status.py), so Slurm's accounting (sacct, slurmdbd) is not needed.
cluster: "sbatch --parsable --job-name=sm-{rule} --cpus-per-task={threads} --mem={resources.mem_mb} --time={resources.runtime} --output=.snakemake/slurm-%j.log"
cluster-status: "workflow/slurm/status.py"
cluster-cancel: "scancel"
jobs: 64
latency-wait: 30
max-status-checks-per-second: 5
default-resources: ["mem_mb=512", "runtime=10"]
