"""The paper's numerical validations: the MPC's scenarios 1-3 (Figs. 7-9) and the force control's Fig. 6.

Like `benchmarks/`, this package sits above both sides: it closes the GCS's controllers around the
simulator's plant models (the force scenario uses `hil_sim.physics.gripper`'s UG model), so it may import
`gcs` and `hil_sim`; neither of them imports it (only the CLI entry dispatches to `scenarios.cli`).

Rooms: `cli` turns the command line into `options.ScenarioOptions`; `mpc` runs scenarios 1-3 and
`mpc_plot` draws them; `force` runs and draws the force scenario.
"""
