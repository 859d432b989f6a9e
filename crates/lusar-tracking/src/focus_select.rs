//! Choosing the focus setting over frames, with hysteresis, and the stale flag.
//!
//! ## Rule
//! Each scored frame gives every setting `j` a log-likelihood `ℓ_j` ([`crate::focus_score`]). The first scored
//! frame picks the setting with the highest `ℓ`. After that, with `c` the current setting, each other setting keeps
//! Page's CUSUM of its log-likelihood ratio against `c`:
//!
//! ```text
//! C_j ← max(0, C_j + ℓ_j − ℓ_c)
//! ```
//!
//! and the selector switches to the `j` with the largest `C_j` once `C_j > h` ([`FocusConfig::switch_log_odds`],
//! default ln 1000), then resets every `C` to 0. A switch therefore needs accumulated evidence of `h` nats (1000:1)
//! for the other setting, however it is spread over frames: one frame suffices when the settings differ grossly (a
//! wrong focus raises `T_fit` by hundreds), flicker between two near-equal calibrations does not happen. A setting
//! whose fit failed in a frame gets no evidence in it (its `C` is left unchanged; the current setting's failure
//! gives every other setting's `C` the frame's largest excess, `h + 1`, i.e. an immediate switch).
//!
//! ## Stale
//! A frame is **stale** when no setting fits (each rejected by its test at the false-alarm rate α,
//! [`FocusConfig::false_alarm_rate`]): when the correct setting is in the library the flag is raised in at most a
//! fraction α of frames under the null hypothesis. The flag is per frame, without hysteresis, so a display can warn
//! from the first frame the calibration stops explaining the marker. A frame that cannot be scored (too little of
//! the marker) has no flag and leaves the selector as it was.

use crate::calibration_library::CalibrationLibrary;
use crate::error::Result;
use crate::focus_score::{FocusConfig, FocusOutcome, FrameFocusScores};

/// The selector's decision for one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FocusDecision {
    /// The chosen setting (index in the library), `None` before the first scored frame.
    pub setting: Option<usize>,
    /// Whether no setting fits this frame; `None` when the frame could not be scored.
    pub stale: Option<bool>,
    /// Whether the choice changed at this frame.
    pub switched: bool,
    /// The CUSUM evidence (nats) of the strongest challenger after this frame (0 right after a switch).
    pub challenger_evidence: f64,
}

/// The focus-setting selector (see the module documentation).
#[derive(Clone, Debug)]
pub struct FocusSelector {
    current: Option<usize>,
    cusum: Vec<f64>,
    switch_log_odds: f64,
}

impl FocusSelector {
    /// A selector over `library`'s settings with `config`'s switching evidence.
    pub fn new(library: &CalibrationLibrary, config: &FocusConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            current: None,
            cusum: vec![0.0; library.len()],
            switch_log_odds: config.switch_log_odds,
        })
    }

    /// The current setting.
    pub fn current(&self) -> Option<usize> {
        self.current
    }

    /// Takes one frame's outcome and returns the decision.
    pub fn update(&mut self, outcome: &FocusOutcome) -> FocusDecision {
        match outcome {
            FocusOutcome::Scored(s) => self.update_scored(s),
            FocusOutcome::NotScored(_) => FocusDecision {
                setting: self.current,
                stale: None,
                switched: false,
                challenger_evidence: self.cusum.iter().fold(0.0, |m, v| m.max(*v)),
            },
        }
    }

    fn update_scored(&mut self, scores: &FrameFocusScores) -> FocusDecision {
        let stale = Some(scores.stale());
        let ll: Vec<Option<f64>> = scores
            .settings
            .iter()
            .map(|s| s.as_ref().map(|s| s.log_likelihood))
            .collect();
        let Some(c) = self.current else {
            self.current = scores.best();
            return FocusDecision {
                setting: self.current,
                stale,
                switched: self.current.is_some(),
                challenger_evidence: 0.0,
            };
        };
        for (j, l) in ll.iter().enumerate() {
            if j == c || j >= self.cusum.len() {
                continue;
            }
            let Some(lj) = l else { continue };
            let excess = match ll.get(c).copied().flatten() {
                Some(lc) => lj - lc,
                None => self.switch_log_odds + 1.0,
            };
            self.cusum[j] = (self.cusum[j] + excess).max(0.0);
        }
        let (best_j, best_c) = self
            .cusum
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != c)
            .fold((c, 0.0), |m, (j, v)| if *v > m.1 { (j, *v) } else { m });
        if best_j != c && best_c > self.switch_log_odds {
            self.current = Some(best_j);
            self.cusum.iter_mut().for_each(|v| *v = 0.0);
            return FocusDecision {
                setting: self.current,
                stale,
                switched: true,
                challenger_evidence: 0.0,
            };
        }
        FocusDecision {
            setting: self.current,
            stale,
            switched: false,
            challenger_evidence: best_c,
        }
    }
}
