"""``python -m pitch_sim_pkg.launcher``: the same as ``pitch-graph``."""

from pitch_sim_pkg.launcher import main

main()
