"""The pipeline's machinery: what each Snakemake stage runs (``jobs``), the code hash that
reruns what a change touches (``codehash``), one run a results root (``runlock``) and a fix to
Snakemake's scheduler (``scheduling``)."""
