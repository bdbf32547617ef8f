"""Heavy sagging cables: the elastic catenary of one cable, the static poses of the robot on
catenaries, and quasi-static catenaries in the time integration (SI units, frame A)."""
