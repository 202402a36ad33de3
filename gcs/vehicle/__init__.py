"""The vehicle proxy (every setpoint and command goes through it), its state and telemetry plausibility."""
