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

/// No factor (a removed one).
const GONE: u32 = u32::MAX;

/// The factors of `products` with their common pairs shared (see the
/// [module documentation](self)). Deterministic: ties go to the smaller
/// pair.
pub(crate) fn share(products: Vec<Vec<Key>>) -> Shared {
    // Every factor gets a code, in the order of the keys (so that codes
    // compare as keys do); the pairs get the codes after them. The
    // products are one flat array of codes; a factor taken into a pair
    // becomes GONE.
    let mut keys: Vec<Key> = products.iter().flatten().copied().collect();
    keys.sort_unstable();
    keys.dedup();
    let code = |k: &Key| keys.binary_search(k).unwrap_or(0) as u32;
    let mut flat: Vec<u32> = Vec::with_capacity(products.iter().map(Vec::len).sum());
    let mut bounds: Vec<(u32, u32)> = Vec::with_capacity(products.len());
    for fs in &products {
        let start = flat.len() as u32;
        flat.extend(fs.iter().map(code));
        bounds.push((start, flat.len() as u32));
    }
    drop(products);
    let base = keys.len() as u32;
    let pair = |a: u32, b: u32| -> u64 {
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        (u64::from(lo) << 32) | u64::from(hi)
    };
    // Pairs counted; only those in two products or more are followed.
    let mut count: FxHashMap<u64, i32> = FxHashMap::default();
    for &(s, e) in &bounds {
        let fs = &flat[s as usize..e as usize];
        for i in 0..fs.len() {
            for j in i + 1..fs.len() {
                *count.entry(pair(fs[i], fs[j])).or_default() += 1;
            }
        }
    }
    count.retain(|_, c| *c >= 2);
    let mut holders: FxHashMap<u64, Vec<u32>> =
        FxHashMap::with_capacity_and_hasher(count.len(), Default::default());
    for (p, &(s, e)) in bounds.iter().enumerate() {
        let fs = &flat[s as usize..e as usize];
        for i in 0..fs.len() {
            for j in i + 1..fs.len() {
                if let Some(&c) = count.get(&pair(fs[i], fs[j])) {
                    (holders.entry(pair(fs[i], fs[j])))
                        .or_insert_with(|| Vec::with_capacity(c as usize))
                        .push(p as u32);
                }
            }
        }
    }
    let mut heap: BinaryHeap<(i32, std::cmp::Reverse<u64>)> = count
        .iter()
        .map(|(&k, &c)| (c, std::cmp::Reverse(k)))
        .collect();
    let mut pairs: Vec<(u32, u32)> = Vec::new();
    // The products each pair went into (some may have lost it since): the
    // products that hold a pair of a pair are among them.
    let mut within: Vec<Vec<u32>> = Vec::new();
    while let Some((c, std::cmp::Reverse(k))) = heap.pop() {
        // Entries are pushed again when counts change; a stale one is
        // skipped.
        if count.get(&k).copied() != Some(c) || c < 2 {
            continue;
        }
        let v = base + pairs.len() as u32;
        let (a, b) = ((k >> 32) as u32, k as u32);
        pairs.push((a, b));
        let candidates = if b >= base {
            within[(b - base) as usize].clone()
        } else {
            holders.remove(&k).unwrap_or_default()
        };
        let mut went = Vec::with_capacity(candidates.len());
        for p in candidates {
            let (s, e) = bounds[p as usize];
            let fs = &mut flat[s as usize..e as usize];
            let (Some(i), Some(j)) = (
                fs.iter().position(|&f| f == a),
                fs.iter().position(|&f| f == b),
            ) else {
                continue;
            };
            // The pairs of a and b with the other factors go; those of the
            // new value with them come.
            for (m, &o) in fs.iter().enumerate() {
                if m == i || m == j || o == GONE {
                    continue;
                }
                for x in [a, b] {
                    if let Some(e) = count.get_mut(&pair(x, o)) {
                        *e -= 1;
                        if *e >= 2 {
                            heap.push((*e, std::cmp::Reverse(pair(x, o))));
                        }
                    }
                }
                let kv = pair(v, o);
                let e = count.entry(kv).or_default();
                *e += 1;
                let e = *e;
                if e >= 2 {
                    heap.push((e, std::cmp::Reverse(kv)));
                }
            }
            let (first, second) = if i < j { (i, j) } else { (j, i) };
            fs[first] = v;
            fs[second] = GONE;
            went.push(p);
        }
        // Products that lost a pair into the new one no longer hold it.
        for x in [a, b] {
            if x >= base {
                let list = &mut within[(x - base) as usize];
                list.retain(|&p| {
                    let (s, e) = bounds[p as usize];
                    flat[s as usize..e as usize].contains(&x)
                });
            }
        }
        within.push(went);
        count.remove(&k);
    }
    let key = |c: u32| {
        if c < base {
            keys[c as usize]
        } else {
            Key::Pair(c - base)
        }
    };
    Shared {
        pairs: pairs.iter().map(|&(a, b)| (key(a), key(b))).collect(),
        products: (bounds.iter())
            .map(|&(s, e)| {
                (flat[s as usize..e as usize].iter())
                    .filter(|&&c| c != GONE)
                    .map(|&c| key(c))
                    .collect()
            })
            .collect(),
    }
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
