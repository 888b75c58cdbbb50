"""Every plot of tot (the only package that imports matplotlib), one module per kind of result.

    figure.py      a Figure without pyplot (the backend is never changed), save at 150 dpi
    solve.py       ``tot solve``: phase plane with the MVC, tendon forces, percent saturation (Fig. 7)
    saturation.py  percent-saturation maps (Fig. 3): one DOF, along a path, directions
    smooth.py      ``tot smooth``: tensions against the bang-bang ones, phase plane, rates, trade-off
    control.py     ``tot simulate``: tracking error, Lyapunov function, tensions, saturation
    sweep.py       ``tot sweep``: Pareto fronts, time against a parameter, two-parameter maps
    animation.py   pictures and GIF / MP4 animations of a plant along a solution

Every function draws into ``ax=`` where it takes one, returns the Figure and saves it when a
path is given. Import the module you use (``from tot.plots import solve``): this package
imports none of them.
"""
