"""fingerviz web app: a thin viser front end over :mod:`kinematics`.

One direction of flow: a GUI event changes the shared review state (:mod:`app.state`), the state
asks the core for a result, and one function pushes the state to the shared scene and to every
person's page (:mod:`app.session`: their own panels, view options, camera and messages). Typed
values are parsed and explained at the GUI edge (:mod:`app.inputs`). No physics lives in this
package.
"""
