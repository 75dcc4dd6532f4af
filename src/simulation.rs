//! Closed-loop simulation in process: plant, motors, battery and a controller.
