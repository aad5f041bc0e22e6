"""What goes over DDS, without rclpy: the topic contract and the hand-written CDR of the 1 kHz hot path."""
