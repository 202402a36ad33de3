"""Monte-Carlo campaigns: many flights of one mission with varied fields, on a process pool or Ray.

`args` holds the command line (argparse arguments and the typed `CampaignOptions`), `spec` parses and
checks `--vary`, `sampling` draws each run's values from its seed, `runner.fly_one` flies one run in a
subprocess, `engines` spread runs over local slots or a Ray cluster, `store` keeps `campaign.sqlite`,
`report` writes `report.md` and plots, `commands.campaign_main` ties them together.
"""
