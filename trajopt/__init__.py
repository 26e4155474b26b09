"""quadlab.trajopt: trajectories and the QP layer (constant velocity, minimum snap)."""
