"""tot: time-optimal path following of tendon-driven robots and tensegrity structures.

Implements Aldrich, Skelton, Kreutz-Delgado, "Control Synthesis for a Class of Light and
Agile Robotic Tensegrity Structures" (ACC 2003). Data flows one way:
spec -> model -> path dynamics -> constraints -> solver -> result -> plots / CLI.
"""
__version__ = "0.1.0"
