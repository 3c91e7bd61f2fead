//! The ROS 2 adapter (being written).
