#!/usr/bin/env python3
"""Snakemake --cluster-status for Slurm without accounting: prints running, success or failed for
the job id given, from `scontrol show job` (the controller keeps finished jobs for MinJobAge,
300 s by default), falling back to sacct where accounting exists."""
import subprocess
import sys

RUNNING = {"PENDING", "CONFIGURING", "RUNNING", "COMPLETING", "SUSPENDED", "REQUEUED", "RESIZING",
           "REQUEUE_HOLD", "REQUEUE_FED", "SIGNALING", "STAGE_OUT", "STOPPED"}


def state(job):
    p = subprocess.run(["scontrol", "show", "job", "-o", job], capture_output=True, text=True)
    if p.returncode == 0:
        for field in p.stdout.split():
            if field.startswith("JobState="):
                return field.split("=", 1)[1]
    p = subprocess.run(["sacct", "-X", "-n", "-P", "-o", "State", "-j", job], capture_output=True, text=True)
    if p.returncode == 0 and p.stdout.strip():
        return p.stdout.split()[0].split()[0]
    return None


s = state(sys.argv[1])
if s is None:
    print("failed")  # unknown to Slurm: it will never write its output
elif s == "COMPLETED":
    print("success")
elif s in RUNNING:
    print("running")
else:
    print("failed")
