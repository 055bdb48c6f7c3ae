"""The pure core: scenario, obstacles (analytic shapes), geometry, configuration, records,
metrics. numpy only: nothing here imports PyBullet, matplotlib or any other layer."""
