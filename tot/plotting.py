"""The plots of ``tot solve`` under their documented name: tot.plots.solve (see tot.plots)."""
from .plots.solve import *  # noqa: F401,F403
