"""The Drake bin-picking station: diagram, drivers, sensors, task, trial and outcome."""
