"""TEMPORARY re-export of pitch_sim_pkg.output for launcher.py and cli/braking_cmd.py (being
rewritten in parallel); import pitch_sim_pkg.output instead. Delete when nothing imports it."""
from pitch_sim_pkg.output import *  # noqa: F401,F403
