"""The project's few global conventions, stated once (details in ``kinematics/README.md``).

* Core units: millimetres, radians, newtons. Degrees appear only at the GUI edge.
* The 3D scene (viser) and URDF files are in metres; the only mm -> m conversion factor is
  :data:`M_PER_MM`, used by the app's scene code and by the asset generator.
"""

from __future__ import annotations

#: metres per millimetre: multiply a core length (mm) by this to get a scene/URDF length (m).
M_PER_MM: float = 1.0e-3
