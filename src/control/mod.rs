//! Controllers: the thesis's PD/PID laws and a cascaded position controller.
