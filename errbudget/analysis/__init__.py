"""What the engine is used for: budget, allocation, sweeps, metrics, gate, Monte Carlo, the report's tables."""
