//! Seed derivation and the one seeded shuffle every learner uses, so a permutation depends only on its generator.

use rand::{Rng, RngExt};

/// A seed for item `k` of a family keyed by `seed`: SplitMix64 of both, so neighbouring items and neighbouring
/// keys give unrelated streams. (bedding derives each pose's scene seed this way.)
pub fn derive_seed(seed: u64, k: u64) -> u64 {
    let mut z = seed
        ^ k.wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Fisher-Yates shuffle (Knuth vol. 2, algorithm P) with our generator, so the permutation depends only on it.
pub fn shuffle<T>(items: &mut [T], rng: &mut impl Rng) {
    for i in (1..items.len()).rev() {
        let j = rng.random_range(0..=i);
        items.swap(i, j);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn derived_seeds_differ_between_items_and_keys() {
        let a: Vec<u64> = (0..100).map(|k| derive_seed(1, k)).collect();
        let mut sorted = a.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), 100);
        assert_ne!(derive_seed(1, 0), derive_seed(2, 0));
    }

    #[test]
    fn shuffle_is_a_permutation_fixed_by_the_generator() {
        let run = |seed| {
            let mut v: Vec<u32> = (0..50).collect();
            shuffle(&mut v, &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed));
            v
        };
        let mut sorted = run(3);
        assert_eq!(run(3), sorted);
        assert_ne!(run(3), run(4));
        sorted.sort_unstable();
        assert_eq!(sorted, (0..50).collect::<Vec<u32>>());
    }
}
