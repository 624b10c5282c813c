"""pitch_sim: pitch dynamics of a two-axle heavy truck (Cao, Rakheja and Su, 2008).

- ``pitch_sim_pkg.core``: the physics (numpy/scipy only, never rclpy).
- ``pitch_sim_pkg.nodes``: thin rclpy adapters over the core.
- ``pitch_sim_pkg.cli``: command-line tools (``pitch-study``, ``pitch-tables``).
"""

__version__ = "0.1.0"
