"""estimation: kinematic Kalman filter + low-pass, momentum observer (tau_ext), sensor noise,
friction identification."""
