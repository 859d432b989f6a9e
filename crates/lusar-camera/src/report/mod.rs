//! Calibration reports (PNG charts).
