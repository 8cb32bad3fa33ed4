"""pnpy: Petri Net Plans for robots, with a learning layer (UCBVI) built in.

The core (`pnpy.petri`, plans, executor, learning) imports no ROS, torch or OpenCV: those live
in optional extras (`pnpy.ros`, `pnpy.engagement`) and are imported only when used.
"""

__version__ = "0.1.0"
