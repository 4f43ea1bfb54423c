//! Balanced random orders: every value once per group, groups shuffled independently.

use rand::Rng;
use rand::seq::SliceRandom;

/// `n` items drawn from `0..group` in shuffled groups (each value once per complete group).
pub fn balanced(rng: &mut impl Rng, group: usize, n: usize) -> Vec<usize> {
    let mut out = Vec::with_capacity(n + group);
    while out.len() < n {
        let mut g: Vec<usize> = (0..group).collect();
        g.shuffle(rng);
        out.extend(g);
    }
    out.truncate(n);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn every_group_holds_every_value_once() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let order = balanced(&mut rng, 8, 35);
        assert_eq!(order.len(), 35);
        for g in order.chunks(8).filter(|g| g.len() == 8) {
            let mut g = g.to_vec();
            g.sort_unstable();
            assert_eq!(g, (0..8).collect::<Vec<_>>());
        }
        let again = balanced(&mut rand_chacha::ChaCha8Rng::seed_from_u64(4), 8, 35);
        assert_eq!(order, again, "the seed fixes the order");
        let other = balanced(&mut rand_chacha::ChaCha8Rng::seed_from_u64(5), 8, 35);
        assert_ne!(order, other);
    }
}
