//! renderer (to come)
