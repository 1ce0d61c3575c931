"""From a camera frame to the target object's mask and its point cloud in the arm's base frame."""
