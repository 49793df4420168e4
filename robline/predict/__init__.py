"""Know before you run: each placement's predicted error and its probability of meeting
the tolerance, from the robot's stated repeatability and the calibration the task plans
(`placements`); the noise model (`noise`) and the probability of a 2-D Gaussian within a
circle (`yields`). Nothing here reads the virtual cell's truth.
"""
