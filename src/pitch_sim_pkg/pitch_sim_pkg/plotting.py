"""TEMPORARY re-export of pitch_sim_pkg.cli.plotting for scripts/ and cli/braking_cmd.py (being
rewritten in parallel); import pitch_sim_pkg.cli.plotting instead. Delete when nothing imports it."""
from pitch_sim_pkg.cli.plotting import *  # noqa: F401,F403
