"""Design: metrics, allocation, sweeps and their cost (the renovation moves these modules here)."""
