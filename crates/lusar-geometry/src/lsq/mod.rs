//! Sparse Levenberg-Marquardt least squares (work in progress on its own branch).
