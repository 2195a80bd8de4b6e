"""Pictures: a problem and its grasps as SVG, and the tables of batch work."""
