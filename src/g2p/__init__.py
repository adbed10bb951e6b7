"""G2P: General-to-Particular lifelong learning of kinematic control, tendon-driven quadruped."""

__version__ = "0.1.0"
