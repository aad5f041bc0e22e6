"""The sampled loop, free of ROS: its reference trajectories, the offline closed loop that the ROS graph
reproduces bit for bit, the network impairments between plant and controller, and a loop process's scheduling."""
