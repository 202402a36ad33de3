"""Monte-Carlo campaigns: many flights of one mission with varied fields, on warm local workers or Ray.

`args` holds the command line (argparse arguments and the typed `CampaignOptions`), `spec` parses and
checks `--vary`, `sampling` draws each run's values from its seed, `budget` sets each run's default
time-out from its mission's time budget, `runner.fly_one` flies one run in a process of its own (a warm
worker, `pool` and `worker`, or a fresh one per run), `engines` spread runs over local slots or a Ray
cluster, `store` keeps `campaign.sqlite`, `report` writes `report.md` and plots, `commands.campaign_main`
ties them together.
"""
