//! `--shard I/N`: one of `N` contiguous ranges of unit indices.

/// `--shard I/N`: the `I`-th (1-based) of `N` contiguous, disjoint ranges of indices that
/// together cover `0..R`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which shard, `1 ≤ i ≤ n`.
    pub i: u64,
    /// How many.
    pub n: u64,
}

impl Shard {
    /// Parse `I/N` (integers, `1 ≤ I ≤ N`).
    pub fn parse(text: &str) -> Option<Shard> {
        let (i, n) = text.trim().split_once('/')?;
        let (i, n) = (i.trim().parse::<u64>().ok()?, n.trim().parse::<u64>().ok()?);
        (i >= 1 && i <= n).then_some(Shard { i, n })
    }

    /// Its indices among `0..total`: `[⌊(I−1)R/N⌋, ⌊IR/N⌋)`, so shard sizes differ by at most
    /// one.
    pub fn range(&self, total: u64) -> std::ops::Range<u64> {
        let at = |k: u64| (u128::from(k) * u128::from(total) / u128::from(self.n)) as u64;
        at(self.i - 1)..at(self.i)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.i, self.n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_the_range_disjointly() {
        for total in [1u64, 2, 7, 16, 300, 1001] {
            for n in 1..=total.min(9) {
                let mut next = 0;
                for i in 1..=n {
                    let r = Shard { i, n }.range(total);
                    assert_eq!(r.start, next);
                    let len = r.end - r.start;
                    assert!(len == total / n || len == total / n + 1, "{total} {i}/{n}");
                    next = r.end;
                }
                assert_eq!(next, total);
            }
        }
        assert_eq!(Shard::parse(" 2/4 "), Some(Shard { i: 2, n: 4 }));
        for bad in ["0/4", "5/4", "2", "a/b", "-1/3", "1/0", ""] {
            assert_eq!(Shard::parse(bad), None, "{bad}");
        }
    }
}
