"""Deploy on the real robot: CubeMars MIT-mode CAN codec, safety, control loop."""
