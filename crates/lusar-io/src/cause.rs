//! [`Cause`]: another library's error kept as the `#[source]` of an error enum that must stay `Clone` and
//! `PartialEq` (lusar-camera's and lusar-plot's: their hot-path variants are compared in tests and copied freely).
//! The error is shared (`Arc`), and two causes are equal when their messages are.

use std::sync::Arc;

/// Another library's error (the operating system's, an encoder's, a parser's, a plotter's) kept as a cause.
#[derive(Debug, Clone)]
pub struct Cause(pub Arc<dyn std::error::Error + Send + Sync + 'static>);

impl Cause {
    /// Keeps `e` as a cause.
    pub fn new(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        Self(Arc::new(e))
    }

    /// The kept error as its own type, if it is a `T` (a variant's `source()` returns this wrapper; this reaches
    /// the original error).
    pub fn downcast_ref<T: std::error::Error + 'static>(&self) -> Option<&T> {
        self.0.downcast_ref::<T>()
    }
}

impl PartialEq for Cause {
    fn eq(&self, other: &Self) -> bool {
        self.0.to_string() == other.0.to_string()
    }
}

impl std::fmt::Display for Cause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::error::Error for Cause {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cause_reaches_its_error_and_compares_by_message() {
        let io = || std::io::Error::new(std::io::ErrorKind::NotFound, "gone");
        let c = Cause::new(io());
        assert_eq!(
            c.downcast_ref::<std::io::Error>().unwrap().kind(),
            std::io::ErrorKind::NotFound
        );
        assert!(c.downcast_ref::<std::fmt::Error>().is_none());
        assert_eq!(c, Cause::new(io()));
        assert_ne!(c, Cause::new(std::io::Error::other("other")));
        assert_eq!(c.to_string(), "gone");
    }
}
