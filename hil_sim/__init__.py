"""aerograsp hil_sim."""
