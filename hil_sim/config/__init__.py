"""Typed models of a mission's `sim:` section and the realism presets (imports only aerocommon)."""
