"""nip_twin: digital twin and vibration monitor of a soft calender nip (Yuan & Järvenpää 2009).

The numerical core (params, model, integrator, history, analysis, estimators, prediction, replay, fit) imports no ROS
module; the ROS 2 nodes live in :mod:`nip_twin.nodes`.
"""

__version__ = "0.1.0"
