"""The percent-saturation maps under their documented name: tot.plots.saturation (see tot.plots)."""
from .plots.saturation import *  # noqa: F401,F403
