"""Built-in scenarios shipped as TOML files (see planner.scenario.load_scenario)."""
