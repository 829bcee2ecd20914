//! Common factors of products: a body's products that share two factors
//! multiply them once.
//!
//! The CAS shares whole nodes only: `m_2 * l_1 * cos(q_1) * x` and
//! `l_1 * cos(q_1) * y` are two products that multiply `l_1 * cos(q_1)`
//! each. Here the products of one body are rewritten so that a pair of
//! factors that occurs together in several products becomes one value,
//! computed once and multiplied by: the pair that occurs in the most
//! products first, again and again (the new value can pair with others,
//! so a shared triple becomes a pair of a pair), until no pair occurs
//! twice. Each rewrite saves one multiplication per product but one. The
//! order of the multiplications changes, and with it the rounding; the
//! tape records the new order, which the generated code and the
//! interpreter both follow.

use std::collections::BinaryHeap;

use rustc_hash::FxHashMap;

/// A factor of a product: a node, a positive number (by its bits), or a
/// shared pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(crate) enum Key {
    Node(u32),
    Num(u64),
    Pair(u32),
}

/// The products rewritten: each product's factors (in their order, a
/// shared pair at the place of its first factor), and the pairs.
#[derive(Debug, Default)]
pub(crate) struct Shared {
    /// Pair `k` is `pairs[k].0 * pairs[k].1`.
    pub pairs: Vec<(Key, Key)>,
    /// Per product (in the order given), its factors.
    pub products: Vec<Vec<Key>>,
}

/// The factors of `products` with their common pairs shared (see the
/// [module documentation](self)). Deterministic: ties go to the smaller
/// pair.
pub(crate) fn share(products: Vec<Vec<Key>>) -> Shared {
    let mut products = products;
    let ordered = |a: Key, b: Key| if a < b { (a, b) } else { (b, a) };
    // Pairs counted; only those in two products or more are followed.
    let mut count: FxHashMap<(Key, Key), i32> = FxHashMap::default();
    for fs in &products {
        for i in 0..fs.len() {
            for j in i + 1..fs.len() {
                *count.entry(ordered(fs[i], fs[j])).or_default() += 1;
            }
        }
    }
    count.retain(|_, c| *c >= 2);
    let mut holders: FxHashMap<(Key, Key), Vec<u32>> =
        FxHashMap::with_capacity_and_hasher(count.len(), Default::default());
    for (p, fs) in products.iter().enumerate() {
        for i in 0..fs.len() {
            for j in i + 1..fs.len() {
                let k = ordered(fs[i], fs[j]);
                if let Some(&c) = count.get(&k) {
                    (holders.entry(k))
                        .or_insert_with(|| Vec::with_capacity(c as usize))
                        .push(p as u32);
                }
            }
        }
    }
    let mut heap: BinaryHeap<(i32, std::cmp::Reverse<(Key, Key)>)> = count
        .iter()
        .map(|(&k, &c)| (c, std::cmp::Reverse(k)))
        .collect();
    let mut pairs = Vec::new();
    while let Some((c, std::cmp::Reverse(k))) = heap.pop() {
        // Entries are pushed again when counts change; a stale one is
        // skipped.
        if count.get(&k).copied() != Some(c) || c < 2 {
            continue;
        }
        let v = Key::Pair(pairs.len() as u32);
        pairs.push(k);
        let (a, b) = k;
        for p in holders.remove(&k).unwrap_or_default() {
            let fs = &mut products[p as usize];
            let (Some(i), Some(j)) = (
                fs.iter().position(|&f| f == a),
                fs.iter().position(|&f| f == b),
            ) else {
                continue;
            };
            // The pairs of a and b with the other factors go; those of the
            // new value with them come.
            for (m, &o) in fs.iter().enumerate() {
                if m == i || m == j {
                    continue;
                }
                for x in [a, b] {
                    if let Some(e) = count.get_mut(&ordered(x, o)) {
                        *e -= 1;
                        if *e >= 2 {
                            heap.push((*e, std::cmp::Reverse(ordered(x, o))));
                        }
                    }
                }
                let kv = ordered(v, o);
                let e = count.entry(kv).or_default();
                *e += 1;
                let e = *e;
                holders.entry(kv).or_default().push(p);
                if e >= 2 {
                    heap.push((e, std::cmp::Reverse(kv)));
                }
            }
            let (first, second) = if i < j { (i, j) } else { (j, i) };
            fs[first] = v;
            fs.remove(second);
        }
        count.remove(&k);
    }
    Shared { pairs, products }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_pairs_and_pairs_of_pairs() {
        let n = Key::Node;
        // a b c x, a b c y, a b z: (a, b) in three, then (ab, c) in two.
        let s = share(vec![
            vec![n(1), n(2), n(3), n(10)],
            vec![n(1), n(2), n(3), n(11)],
            vec![n(1), n(2), n(12)],
            vec![n(4), n(5)],
        ]);
        assert_eq!(s.pairs, [(n(1), n(2)), (n(3), Key::Pair(0))]);
        assert_eq!(
            s.products,
            [
                vec![Key::Pair(1), n(10)],
                vec![Key::Pair(1), n(11)],
                vec![Key::Pair(0), n(12)],
                vec![n(4), n(5)],
            ]
        );
    }
}
