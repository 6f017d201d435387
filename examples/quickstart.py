"""Quick start: Case 1's arm carries 6 kg. Solve, verify, plot (headless; figures in --out DIR)."""

import argparse
import logging
import tempfile

import maxload
from maxload.show.plots import write_figures

logging.basicConfig(level=logging.INFO, format="%(message)s")
parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--out", help="directory for the figures (default: a temporary one)")
out = parser.parse_args().out or tempfile.mkdtemp(prefix="maxload-quickstart-")

task = maxload.load_task("wheeled-2link")  # a bundled task, or a path to a .toml file
sol = maxload.solve_tpbvp(task, payload=6.0)  # the Pontryagin TPBVP at m_p = 6 kg
check = maxload.verify(sol, task)  # open-loop replay of the solution's torques
write_figures(sol, task, out)  # joint angles, velocities, torques and path (PNG + SVG)
logging.info("converged %s, verified %s, figures in %s", sol.success, check.passed, out)
raise SystemExit(0 if sol.success and check.passed else 1)
