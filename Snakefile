# G2P quadruped study: scaling babbling -> per-case babbling -> learning (refinements per case,
# in curriculum order) -> frozen-model backward tests -> tables -> statistics, figures, summary.
# Full study: `snakemake --cores 2`; quick preset: add `--configfile config/quick.yaml`.

configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/audit.smk"
include: "workflow/rules/babble.smk"
include: "workflow/rules/learn.smk"
include: "workflow/rules/backward.smk"
include: "workflow/rules/ceiling.smk"
include: "workflow/rules/tables.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/injury.smk"
include: "workflow/rules/videos.smk"


# Each group the files one job writes (a report of a stopped run keeps the finished groups).
rule all:
    input:
        target_groups(
            [
                [results("tables/forward.parquet")],
                [results("tables/backward.parquet")],
                [results("tables/anova.parquet")],
                [results("figures/forward")],
                [results("figures/backward")],
                [results("summary.md")],
                [results("tables/replication.parquet"), results("replication.md")],
                [results("audit/body.parquet"), results("audit/postures.png")],
                *([t] for t in INJURY_TARGETS),
                *([t] for t in CEILING_TARGETS),
            ]
        ),
    default_target: True
