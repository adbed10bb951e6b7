"""Learning: from babbling to a map refined on every attempt, in the paper's order.

- ``babble``: motor babbling, random activations held for random times;
- ``tasks``: the desired trajectories (cyclical, point to point) and their joint boxes;
- ``metrics``: the error of an attempt, the measure every refinement and table uses;
- ``net``: the inverse map, kinematics to activations (single, multi, hybrid; linear or not);
- ``moments``, ``minibatch``, ``training``: training the map (the linear map off its batches'
  moments, a nonlinear one by gradients), with early stopping;
- ``reference``: the least-squares affine map of the same rows (what the map's form allows);
- ``ceiling``: the learnable ceiling, a wide net trained to convergence on the same rows;
- ``controller``, ``nonlinear``: the controllers (feedforward map, feedback, touch), and
  ``closed_loop``, which runs them step by step with the simulator, compiled;
- ``perform``: one attempt at a task and its score; the backward test of a frozen map;
- ``checkpoint``: a map saved and read back;
- ``curriculum``: babble, attempt and refine, case after case: one run of the study.

Arrows run downward only: learning imports the body (``g2p.body``) and the settings, never
the analysis, the pipeline or the tools.
"""
