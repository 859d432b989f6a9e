//! Helpers shared by the integration tests (data and scratch folders come from `lusar-testdata`).
#![allow(dead_code)]

/// The numbers of the header line `key = ...` (MetaImage), read directly from the file's text.
pub fn header_numbers(bytes: &[u8], key: &str) -> Vec<f64> {
    let text = String::from_utf8_lossy(&bytes[..bytes.len().min(4 << 20)]);
    let line = text
        .lines()
        .find(|l| l.split('=').next().map(str::trim) == Some(key))
        .unwrap_or_else(|| panic!("no line {key}"));
    line.split_once('=')
        .unwrap()
        .1
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect()
}
