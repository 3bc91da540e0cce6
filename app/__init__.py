"""fingerviz web app: a thin viser front end over :mod:`kinematics`.

One direction of flow: a GUI event changes the review state (:mod:`app.state`), the state asks
the core for a result, and one function per model pushes the state to the scene and the GUI
readouts. No physics lives in this package.
"""
