"""The body and its simulation: what the learner acts on, and nothing of the learner.

- ``model``: a compiled case (``Body``): the MuJoCo model and where its state lives;
- ``quadruped``: the tendon-driven quadruped, one parametric description built per case;
- ``mjcf``: a user's muscle-driven MJCF model (MyoSuite's finger and arm, the user's own);
- ``cases``: a config's case as a compiled body, of either kind;
- ``check``: a config checked against its body, once, before any job runs;
- ``sim``: open-loop simulation (MuJoCo's rollout), holding postures, the trial records' steps;
- ``trial``: the per-step record of a trial, as a table.

This package's own module holds no code, so importing one of its modules costs (and hashes)
only that module.
"""
