"""Workspaces: where the platform can be held, by the capacity margin (geometric, with its
compiled kernel) and by LP, over pose sequences (positions of G in frame A [m])."""
