//! The protocol's groups of calibration poses (the paper's section 2, made precise in issue 13).
//!
//! Of the `n` calibration poses, a *group* of size `k` is a uniformly random k-subset, drawn independently of the
//! other groups, so groups overlap (two groups of 15 out of 30 share 7.5 poses on average; two of 10 share 3.3).
//! The paper's plan: ten groups of 10, ten of 15 and the one group of all 30. Each group's `probe_from_image` is
//! calibrated from its poses alone; a table cell is the mean ± SD over the groups of one size.
//!
//! The subset is drawn by a partial Fisher-Yates shuffle of `0..n` (the first `k` of a uniformly random
//! permutation), then sorted, from one `ChaCha8Rng` seeded per plan, so the same seed gives the same groups.

use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::error::{ExperimentError, Result};

/// The paper's number of calibration poses.
pub const PAPER_POSES: usize = 30;
/// The paper's group sizes and how many groups of each (the full set once: there is only one).
pub const PAPER_PLAN: [(usize, usize); 3] = [(10, 10), (15, 10), (30, 1)];

/// One group: the indices (into the calibration poses) it uses, sorted.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct PoseGroup {
    /// The group's size.
    pub size: usize,
    /// Its number among the groups of that size (0-based).
    pub index: usize,
    /// The poses it uses, increasing.
    pub poses: Vec<usize>,
}

/// All groups of a study.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct GroupPlan {
    /// Number of calibration poses the groups are drawn from.
    pub poses: usize,
    /// The groups, by size in the plan's order, then by index.
    pub groups: Vec<PoseGroup>,
}

impl GroupPlan {
    /// Draws `count` groups of each `size` in `plan` from `poses` poses. A size equal to `poses` gives the full set
    /// (every such group is the same set, so asking for more than one of it is refused).
    ///
    /// # Errors
    /// A size of 0 or larger than `poses`, a count of 0, or several groups of the full set.
    pub fn draw(poses: usize, plan: &[(usize, usize)], seed: u64) -> Result<Self> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut groups = Vec::new();
        for &(size, count) in plan {
            if size == 0 || size > poses {
                return Err(ExperimentError::InvalidProtocol(format!(
                    "a group of {size} poses out of {poses}"
                )));
            }
            if count == 0 {
                return Err(ExperimentError::InvalidProtocol(format!(
                    "no group of size {size}"
                )));
            }
            if size == poses && count > 1 {
                return Err(ExperimentError::InvalidProtocol(format!(
                    "{count} groups of all {poses} poses would all be the same group"
                )));
            }
            for index in 0..count {
                groups.push(PoseGroup {
                    size,
                    index,
                    poses: k_subset(&mut rng, poses, size),
                });
            }
        }
        Ok(Self { poses, groups })
    }

    /// The groups of one size.
    pub fn of_size(&self, size: usize) -> impl Iterator<Item = &PoseGroup> {
        self.groups.iter().filter(move |g| g.size == size)
    }
}

/// The paper's plan ([`PAPER_PLAN`] over [`PAPER_POSES`]).
pub fn paper_groups(seed: u64) -> Result<GroupPlan> {
    GroupPlan::draw(PAPER_POSES, &PAPER_PLAN, seed)
}

/// A uniformly random k-subset of `0..n`, sorted (partial Fisher-Yates).
fn k_subset(rng: &mut ChaCha8Rng, n: usize, k: usize) -> Vec<usize> {
    let mut all: Vec<usize> = (0..n).collect();
    for i in 0..k {
        let j = rng.random_range(i..n);
        all.swap(i, j);
    }
    let mut out = all[..k].to_vec();
    out.sort_unstable();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_plan_has_its_sizes_and_counts_and_distinct_poses() {
        let plan = paper_groups(7).unwrap();
        assert_eq!(plan.groups.len(), 21);
        for (size, count) in PAPER_PLAN {
            let of: Vec<_> = plan.of_size(size).collect();
            assert_eq!(of.len(), count);
            for g in of {
                assert_eq!(g.poses.len(), size);
                assert!(g.poses.windows(2).all(|w| w[0] < w[1]), "sorted, distinct");
                assert!(g.poses.iter().all(|&p| p < PAPER_POSES));
            }
        }
        let full = plan.of_size(30).next().unwrap();
        assert_eq!(full.poses, (0..30).collect::<Vec<_>>());
    }

    #[test]
    fn the_same_seed_gives_the_same_groups_and_another_seed_others() {
        assert_eq!(paper_groups(3).unwrap(), paper_groups(3).unwrap());
        assert_ne!(paper_groups(3).unwrap(), paper_groups(4).unwrap());
    }

    #[test]
    fn groups_are_uniform_k_subsets_and_overlap_as_expected() {
        // Each pose is in a group of k out of n with probability k/n; two independent groups share k²/n poses on
        // average. Over 4000 groups of 15 of 30: 2000 ± 3 sd (sd = sqrt(4000 · 0.5 · 0.5) ≈ 31.6) per pose.
        let plan = GroupPlan::draw(30, &[(15, 4000)], 11).unwrap();
        let mut counts = [0usize; 30];
        for g in &plan.groups {
            for &p in &g.poses {
                counts[p] += 1;
            }
        }
        for (p, &c) in counts.iter().enumerate() {
            assert!((c as f64 - 2000.0).abs() < 3.0 * 31.7, "pose {p}: {c}");
        }
        let shared: f64 = plan
            .groups
            .chunks(2)
            .map(|w| w[0].poses.iter().filter(|p| w[1].poses.contains(p)).count() as f64)
            .sum::<f64>()
            / 2000.0;
        // Hypergeometric mean 7.5, variance 15·15·15·15/(30²·29) ≈ 1.94: the mean of 2000 is within ±0.1 (3 sd).
        assert!((shared - 7.5).abs() < 0.1, "mean overlap {shared}");
    }

    #[test]
    fn impossible_plans_are_refused() {
        for plan in [vec![(0, 3)], vec![(31, 1)], vec![(10, 0)], vec![(30, 2)]] {
            assert!(GroupPlan::draw(30, &plan, 1).is_err(), "{plan:?}");
        }
    }
}
