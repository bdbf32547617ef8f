"""The platform on straight cables: the robot, kinematics, Newton-Euler dynamics with cable
mass, integrators, outputs, force distribution, stiffness and free vibration, pairings.

SI units, angles in radians; frame A fixed, frame B on the platform at its centre of mass G.
"""
