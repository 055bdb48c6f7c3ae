"""Many trials: the seed's benchmark (and, later, sweeps into a results store)."""
