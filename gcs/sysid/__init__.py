"""`aerograsp identify`: the fit of eq. (7) (sans-IO) and the flying that feeds it."""
