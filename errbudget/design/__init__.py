"""Design studies over the engine: metrics, allocation, sweeps and their cost, the report's tables, the cheapest
choice of parts that meets the spec (optimize) and the sensitivities of the error."""
