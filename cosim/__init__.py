"""Co-simulation of the gyroscope plant and the FOSMC(+STC) controller FMUs with fmpy, and the reports
built on it."""
