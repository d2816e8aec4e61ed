"""The simulated quadrotor (plant): pure numerics, imports nothing from flightlog or cli."""
