"""Robots as files: the MJCF model of a robot, the CASPR importer, the robot library's
scenarios, the preset's model folder and the drawing child process."""
