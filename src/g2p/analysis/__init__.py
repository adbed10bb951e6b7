"""Analysis: what the study measured, from its result tables.

- ``tables``: the forward (every attempt) and backward (the frozen final map) tables;
- ``stats``: the paper's comparisons, one-way ANOVA per case, the configurations in words;
- ``figures``: the paper's Figure 2 (forward learning) and Figure 3 (backward generalization);
- ``summary``: the headline table and the paper's claims, as Markdown;
- ``limits``: which limit binds, cell by cell: the map's form or its data;
- ``replication``: the pipeline on the authors' robot against the authors' published medians;
- ``injury``, ``survival``: learning through injury: recovery, Kaplan-Meier survival,
  equivalence and the healthy body;
- ``audit``: the body audit (postures held, babbling's reach, the task boxes).

Analysis reads tables and runs no learning; ``audit`` alone simulates the body.
"""
