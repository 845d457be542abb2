"""Every writer: tables, CSV, JSON, JUnit, plots, output files; the only place display units appear."""
