"""Many trials: sweeps into a results store, the bench preset, one executor, one summary."""
