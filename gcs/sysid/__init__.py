"""`aerograsp identify`: velocity steps -> k_i, tau_i of the kinematic model (6) by eq. (7).

`fit` (sans-IO: step records in, k, tau, dead time and residual out) <- `experiment` (sans-IO: the
step schedule on vehicle time and its records) <- `fly` (asyncio: the experiments over MAVLink through
the vehicle proxy) <- `command` (typed `IdentifyOptions`, output, exit codes).
"""
