"""Write ``example.ipynb`` (no outputs: the test and the reader run it).

Run from anywhere: ``python docs/notebooks/make_example.py``.  The notebook is kept in
the repository; this script is how it was made, so a change is a reviewable diff here.
"""

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

CELLS = [
    new_markdown_cell(
        "# flightlog in a notebook\n\n"
        "A bundled sample throw (paper test 1), opened, replayed through the deployment "
        "controller, windowed, and replayed again with another launch threshold. Run it "
        "from `docs/notebooks/` (Jupyter does), with flightlog installed in the kernel."
    ),
    new_code_cell(
        "from pathlib import Path\n\n"
        "import flightlog\n"
        "from controller import ControllerParams\n\n"
        'SAMPLE = Path("../../sample_logs/paper-test-1.mcap")\n'
        "log = flightlog.open_log(SAMPLE)\n"
        "log"
    ),
    new_markdown_cell(
        "The log shows its streams (samples, rate, span) and events. `print(log)` is one "
        "line; `log.summary()` a few:"
    ),
    new_code_cell("print(log)\nprint(log.summary())"),
    new_markdown_cell(
        "Replay it: the Trace shows its events, its outcome (the simulated log's truth "
        "stream knows it) and the three switches."
    ),
    new_code_cell("result = flightlog.replay_log(log)\nresult.trace"),
    new_code_cell(
        "frame = result.trace.to_frame()  # pandas, SPEC's column names\n"
        'frame[["t", "gamma_mu", "gamma_a", "gamma_R", "err_x", "omega_1"]].describe()'
    ),
    new_markdown_cell(
        "A time window, as the CLI's `--start`/`--end`, and a parameter by its flat name "
        "(`alpha_mu` lives in `gains`): a higher launch threshold detects the launch later "
        "in the same push."
    ),
    new_code_cell(
        "window = flightlog.replay_log(SAMPLE, start=5, end=12)\n"
        "stricter = flightlog.replay_log(SAMPLE, ControllerParams().replace(alpha_mu=24.0), "
        "start=5, end=12)\n"
        "launches = {\n"
        '    "default": window.trace.events.t_launch,\n'
        '    "alpha_mu = 24": stricter.trace.events.t_launch,\n'
        "}\n"
        "launches"
    ),
    new_code_cell(
        "%matplotlib inline\n"
        "result.trace.plot();  # matplotlib: switches, attitude error, motor speeds"
    ),
]


def main() -> None:
    nb = new_notebook(cells=CELLS)
    nb.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3",
        "language": "python",
    }
    path = Path(__file__).with_name("example.ipynb")
    nbformat.write(nb, path)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
