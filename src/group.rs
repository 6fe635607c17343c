//! Stage 4 — grouping: chart textures into N groups of balanced size, one group per atlas.
//!
//! The paper's algorithm: sort the textures (compressed sizes, padding included) by texel count,
//! descending. For a group budget A, a group starts with the largest remaining texture and takes
//! each next texture, in order, that still fits under A; F(A) is the number of groups. F(A) = N is
//! solved by bisection on A.
//!
//! This greedy is first-fit decreasing, which is not monotone in A (a larger budget can give more
//! groups: see the test `a_bin_packing_anomaly_is_handled`). The bisection therefore keeps as its
//! upper end only budgets it has evaluated with F(A) ≤ N, so the budget it returns is verified; it
//! is the smallest such budget it evaluated, and it stops once the bracket is narrower than
//! [`BISECTION_TOLERANCE`] of it (at most [`MAX_BISECTION_STEPS`] steps); [`crate::search`] does it.

use crate::search;

/// Relative width of the final bisection bracket.
pub const BISECTION_TOLERANCE: f64 = 1e-3;
/// Upper bound on bisection steps (the tolerance is reached long before for any real list).
pub const MAX_BISECTION_STEPS: u32 = 64;

/// Groups of item indices for budget `budget`, from sizes sorted in descending order.
/// Every group's sum is at most the budget, except a group of one item larger than it.
pub fn groups(sorted_sizes: &[u64], budget: u64) -> Vec<Vec<usize>> {
    let mut remaining: Vec<usize> = (0..sorted_sizes.len()).collect();
    let mut out = Vec::new();
    while let Some((&first, rest)) = remaining.split_first() {
        let mut sum = sorted_sizes[first];
        let mut group = vec![first];
        let mut left = Vec::with_capacity(rest.len());
        for &i in rest {
            if sum + sorted_sizes[i] <= budget {
                sum += sorted_sizes[i];
                group.push(i);
            } else {
                left.push(i);
            }
        }
        out.push(group);
        remaining = left;
    }
    out
}

/// F(A): the number of groups for budget A.
pub fn group_count(sorted_sizes: &[u64], budget: u64) -> usize {
    groups(sorted_sizes, budget).len()
}

/// The outcome of the bisection.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Solution {
    /// The budget A, texels: F(A) ≤ N, verified.
    pub budget: u64,
    /// The groups at that budget (indices into the sorted sizes).
    pub groups: Vec<Vec<usize>>,
    /// Bisection steps taken.
    pub steps: u32,
}

/// Solves F(A) ≤ N for the smallest budget it can find, starting from `start` (one atlas's
/// texels). If F(start) ≤ N the start is returned unchanged: when everything fits into fewer
/// atlases at full resolution, fewer are used.
pub fn solve(sorted_sizes: &[u64], n: usize, start: u64) -> Solution {
    debug_assert!(sorted_sizes.windows(2).all(|w| w[0] >= w[1]));
    let n = n.max(1);
    let at_start = groups(sorted_sizes, start);
    if at_start.len() <= n {
        return Solution {
            budget: start,
            groups: at_start,
            steps: 0,
        };
    }
    // F(total) = 1 ≤ N, so the upper end starts verified; the start fails (F(start) > N).
    let total: u64 = sorted_sizes.iter().sum();
    let hi = total.max(start + 1);
    let found = search::bisect(
        start as f64,
        (hi as f64, groups(sorted_sizes, hi)),
        search::Split::Integer,
        MAX_BISECTION_STEPS,
        |a, b| search::relative(BISECTION_TOLERANCE)(a, b) || (a - b).abs() <= 1.0,
        |a| {
            let g = groups(sorted_sizes, a as u64);
            (g.len() <= n).then_some(g)
        },
    );
    Solution {
        budget: found.at as u64,
        groups: found.value,
        steps: found.steps,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f_of_a_on_a_known_list() {
        let sizes = [8, 7, 5, 4, 2, 1];
        // A = 10: {8, 2}, {7, 1}, {5, 4}.
        assert_eq!(groups(&sizes, 10), vec![vec![0, 4], vec![1, 5], vec![2, 3]]);
        assert_eq!(group_count(&sizes, 27), 1);
        assert_eq!(group_count(&sizes, 14), 2);
        // An item larger than the budget still forms a group of its own.
        assert_eq!(groups(&sizes, 6)[0], vec![0]);
    }

    #[test]
    fn fewer_groups_than_atlases_are_kept() {
        let sizes = [100, 50, 20];
        let s = solve(&sizes, 16, 1000);
        assert_eq!((s.budget, s.groups.len(), s.steps), (1000, 1, 0));
    }

    #[test]
    fn bisection_finds_the_balanced_budget() {
        let sizes: Vec<u64> = vec![100; 8];
        let s = solve(&sizes, 4, 100);
        assert_eq!(s.groups.len(), 4);
        assert!(
            s.budget >= 200 && s.budget as f64 <= 200.0 * (1.0 + BISECTION_TOLERANCE) + 1.0,
            "{}",
            s.budget
        );
    }

    /// F(59) = 3 but F(60) = 4 (found by search): the greedy is not monotone.
    #[test]
    fn a_bin_packing_anomaly_is_handled() {
        let sizes = [30, 30, 18, 18, 17, 16, 13, 11, 11, 10, 3];
        assert_eq!(group_count(&sizes, 59), 3);
        assert_eq!(group_count(&sizes, 60), 4);
        let s = solve(&sizes, 3, 40);
        assert_eq!(group_count(&sizes, s.budget), s.groups.len());
        assert!(s.groups.len() <= 3);
        // The smallest budget giving at most 3 groups, by exhaustion:
        let smallest = (40..=177).find(|&a| group_count(&sizes, a) <= 3).unwrap();
        assert!(s.budget >= smallest);
        assert!(s.steps <= MAX_BISECTION_STEPS);
    }

    #[test]
    fn never_more_than_n_groups_on_random_lists() {
        let mut state = 99u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            state >> 33
        };
        for _ in 0..300 {
            let len = 1 + (next() % 60) as usize;
            let mut sizes: Vec<u64> = (0..len).map(|_| 1 + next() % 5000).collect();
            sizes.sort_unstable_by(|a, b| b.cmp(a));
            let n = 1 + (next() % 12) as usize;
            let s = solve(&sizes, n, 4096);
            assert!(s.groups.len() <= n);
            assert_eq!(groups(&sizes, s.budget), s.groups);
            let mut all: Vec<usize> = s.groups.concat();
            all.sort_unstable();
            assert_eq!(all, (0..len).collect::<Vec<_>>());
        }
    }
}
