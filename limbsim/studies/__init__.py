"""Studies over many postures: batches, maps, Monte Carlo, sensitivities, tasks, their executors."""
