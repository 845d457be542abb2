"""Design studies over the engine: metrics, allocation, sweeps and their cost, the report's tables."""
