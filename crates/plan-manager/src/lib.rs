//! The Plan Manager service: recognises requests for robot actions and returns plans.
