//! Renderer (filled in later).
