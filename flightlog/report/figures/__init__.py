"""The paper-style figures of a report.

- :mod:`.catalog` -- the figure set in the paper's order (``FIGURES``, ``FigureSpec``);
- :mod:`.switching` -- launch and free-fall detection (Figs. 5, 6, 16);
- :mod:`flightlog.log.attitude` -- references, q against q_d, Euler angles (Figs. 7-14, 17-23);
- :mod:`.actuation` -- altitude (Fig. 15), rates, attitude error, rotor speeds;
- :mod:`.trajectory` -- the 3-D trajectory of a closed-loop run.

Their shared look is :mod:`flightlog.report.style`.
"""
