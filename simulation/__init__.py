"""The truth simulator: spacecraft description, sensors, actuators, scenarios, results,
plots, Monte Carlo campaigns and the ``leosim`` command line."""
