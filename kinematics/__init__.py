"""fingerviz kinematics core: pure numpy models of underactuated robotic fingers.

Nothing in this package knows a GUI exists: it imports numpy (and the standard library) only.
Units everywhere: millimetres, radians, newtons. Conventions: ``kinematics/README.md``.
"""
