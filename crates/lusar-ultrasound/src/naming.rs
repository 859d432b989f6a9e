//! Converting transform names between PLUS and lusar, at the file boundary only.
//!
//! PLUS names a transform `AToB` ("ProbeToTracker"): it maps A coordinates to B coordinates. lusar names the same
//! transform `b_from_a` (`tracker_from_probe`) so that names compose like fractions
//! (`tracker_from_image = tracker_from_probe * probe_from_image`). Frame names are converted from CamelCase to
//! snake_case (`TransducerOriginPixel` → `transducer_origin_pixel`) and back.

/// lusar's name for a PLUS transform name: `"ProbeToTracker"` → `"tracker_from_probe"`. A trailing `Transform`
/// (as in the frame field `ProbeToTrackerTransform`) is ignored. `None` unless the name is `<From>To<To>` with
/// both parts non-empty, starting with an upper-case letter, and made of ASCII letters and digits.
pub fn lusar_name_from_plus(plus: &str) -> Option<String> {
    let plus = plus.strip_suffix("Transform").unwrap_or(plus);
    let (from, to) = split_plus_name(plus)?;
    Some(format!("{}_from_{}", snake_case(to), snake_case(from)))
}

/// PLUS's name for a lusar transform name: `"tracker_from_probe"` → `"ProbeToTracker"`. `None` unless the name is
/// `<to>_from_<from>` with both parts non-empty lower-case snake_case.
pub fn plus_name_from_lusar(lusar: &str) -> Option<String> {
    let (to, from) = lusar.split_once("_from_")?;
    if !is_snake(to) || !is_snake(from) {
        return None;
    }
    Some(format!("{}To{}", camel_case(from), camel_case(to)))
}

/// Splits `AToB` into `("A", "B")` at the `To` that is followed by an upper-case letter. When several `To`s
/// qualify (`PhotoToTool`), the first one whose left part is a valid frame name is used.
fn split_plus_name(plus: &str) -> Option<(&str, &str)> {
    let bytes = plus.as_bytes();
    let mut i = 1;
    while i + 2 < bytes.len() {
        if &bytes[i..i + 2] == b"To" && bytes[i + 2].is_ascii_uppercase() {
            let (from, to) = (&plus[..i], &plus[i + 2..]);
            if is_camel(from) && is_camel(to) {
                return Some((from, to));
            }
        }
        i += 1;
    }
    None
}

fn is_camel(s: &str) -> bool {
    s.chars().next().is_some_and(|c| c.is_ascii_uppercase())
        && s.chars().all(|c| c.is_ascii_alphanumeric())
}

fn is_snake(s: &str) -> bool {
    !s.is_empty()
        && !s.starts_with('_')
        && !s.ends_with('_')
        && !s.contains("__")
        && s.chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
}

fn snake_case(camel: &str) -> String {
    let mut out = String::with_capacity(camel.len() + 4);
    let chars: Vec<char> = camel.chars().collect();
    for (i, &c) in chars.iter().enumerate() {
        if c.is_ascii_uppercase() {
            // A new word starts at an upper-case letter after a lower-case letter or digit, or at the last capital
            // of an acronym followed by a lower-case letter (`USProbe` → `us_probe`).
            let prev_lower = i > 0 && !chars[i - 1].is_ascii_uppercase();
            let acronym_end = i > 0
                && chars[i - 1].is_ascii_uppercase()
                && chars.get(i + 1).is_some_and(|n| n.is_ascii_lowercase());
            if prev_lower || acronym_end {
                out.push('_');
            }
            out.push(c.to_ascii_lowercase());
        } else {
            out.push(c);
        }
    }
    out
}

fn camel_case(snake: &str) -> String {
    snake
        .split('_')
        .map(|word| {
            let mut cs = word.chars();
            match cs.next() {
                Some(first) => first.to_ascii_uppercase().to_string() + cs.as_str(),
                None => String::new(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plus_to_lusar_and_back() {
        for (plus, lusar) in [
            ("ProbeToTracker", "tracker_from_probe"),
            ("PhantomToReference", "reference_from_phantom"),
            ("ImageToProbe", "probe_from_image"),
            (
                "ImageToTransducerOriginPixel",
                "transducer_origin_pixel_from_image",
            ),
            ("StylusTipToStylus", "stylus_from_stylus_tip"),
        ] {
            assert_eq!(lusar_name_from_plus(plus).as_deref(), Some(lusar), "{plus}");
            assert_eq!(
                plus_name_from_lusar(lusar).as_deref(),
                Some(plus),
                "{lusar}"
            );
        }
        assert_eq!(
            lusar_name_from_plus("ProbeToTrackerTransform").as_deref(),
            Some("tracker_from_probe")
        );
    }

    #[test]
    fn rejects_names_that_are_not_transforms() {
        assert_eq!(lusar_name_from_plus("Timestamp"), None);
        assert_eq!(lusar_name_from_plus("ToTracker"), None);
        assert_eq!(lusar_name_from_plus("ProbeTo"), None);
        assert_eq!(plus_name_from_lusar("tracker"), None);
        assert_eq!(plus_name_from_lusar("Tracker_from_probe"), None);
        assert_eq!(plus_name_from_lusar("_from_probe"), None);
    }
}
