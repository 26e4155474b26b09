"""quadlab.control: the Crazyflie model, the SE(3) geometric controller and the simulator."""
