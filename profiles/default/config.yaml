# Snakemake reads this workflow profile on every run (unless --workflow-profile none).
# Greedy job selection: the default ILP scheduler re-solves a 2-thread integer program over
# every ready job each time a job ends (about a quarter of a core in the full study, 1,215
# jobs) and gains nothing here, where no rule has temporary files to schedule around.
scheduler: greedy
# After a crash or a kill, the jobs that were in flight are redone without asking (their
# outputs were never registered as complete); finished jobs are kept.
rerun-incomplete: true
