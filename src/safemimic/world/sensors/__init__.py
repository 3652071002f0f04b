"""Robot sensors: head depth camera (point cloud), wrist force-torque, proprioception."""
