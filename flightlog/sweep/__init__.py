"""Monte Carlo throw sweeps (issue 6): spec, backends, chunked runner, report."""
