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
    /// The factors of every product, one after the other.
    pub factors: Vec<Key>,
    /// Per product (in the order given), the end of its factors in
    /// `factors`.
    pub ends: Vec<u32>,
}

impl Shared {
    /// The factors of product `p`.
    pub fn product(&self, p: usize) -> &[Key] {
        let start = if p == 0 { 0 } else { self.ends[p - 1] };
        &self.factors[start as usize..self.ends[p] as usize]
    }
}

/// No factor (a removed one).
const GONE: u32 = u32::MAX;

/// The factors of the products with their common pairs shared (see the
/// [module documentation](self)); product `p` has the factors
/// `keys[ends[p - 1]..ends[p]]` (from 0 for the first). Deterministic: ties
/// go to the smaller pair.
pub(crate) fn share(keys: &[Key], ends: &[u32]) -> Shared {
    // Every factor gets a code, in the order of the keys (so that codes
    // compare as keys do); the pairs get the codes after them. The
    // products are one flat array of codes; a factor taken into a pair
    // becomes GONE. Nodes are coded through a table by id, the few other
    // keys by a sorted list after them.
    let max_node = (keys.iter())
        .filter_map(|k| match k {
            Key::Node(f) => Some(*f as usize + 1),
            _ => None,
        })
        .max()
        .unwrap_or(0);
    let mut node_code = vec![GONE; max_node];
    let mut others: Vec<Key> = Vec::new();
    for k in keys {
        match k {
            Key::Node(f) => node_code[*f as usize] = 0,
            k => others.push(*k),
        }
    }
    others.sort_unstable();
    others.dedup();
    let mut coded: Vec<Key> = Vec::with_capacity(max_node.min(keys.len()) + others.len());
    for (f, c) in node_code.iter_mut().enumerate() {
        if *c != GONE {
            *c = coded.len() as u32;
            coded.push(Key::Node(f as u32));
        }
    }
    let n_nodes = coded.len() as u32;
    coded.extend_from_slice(&others);
    let code = |k: &Key| match k {
        Key::Node(f) => node_code[*f as usize],
        k => n_nodes + others.binary_search(k).unwrap_or(0) as u32,
    };
    let mut flat: Vec<u32> = keys.iter().map(code).collect();
    let mut bounds: Vec<(u32, u32)> = Vec::with_capacity(ends.len());
    let mut start = 0;
    for &e in ends {
        bounds.push((start, e));
        start = e;
    }
    let base = coded.len() as u32;
    let pair = |a: u32, b: u32| -> u64 {
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        (u64::from(lo) << 32) | u64::from(hi)
    };
    // Pairs counted; only those in two products or more are followed. The
    // factors of a product are distinct, so a pair's count is the number of
    // products that hold it.
    let n_pairs: usize = (bounds.iter())
        .map(|&(s, e)| {
            let n = (e - s) as usize;
            n * n.saturating_sub(1) / 2
        })
        .sum();
    let mut count: FxHashMap<u64, i32> =
        FxHashMap::with_capacity_and_hasher(n_pairs, Default::default());
    for &(s, e) in &bounds {
        let fs = &flat[s as usize..e as usize];
        for i in 0..fs.len() {
            for j in i + 1..fs.len() {
                *count.entry(pair(fs[i], fs[j])).or_default() += 1;
            }
        }
    }
    count.retain(|_, c| *c >= 2);
    // The products that hold each pair counted twice or more, one run of
    // `holders` per pair: `runs[pair] = (start, filled)`.
    let mut runs: FxHashMap<u64, (u32, u32)> =
        FxHashMap::with_capacity_and_hasher(count.len(), Default::default());
    let mut total = 0u32;
    for (&k, &c) in &count {
        runs.insert(k, (total, 0));
        total += c as u32;
    }
    let mut holders = vec![0u32; total as usize];
    for (p, &(s, e)) in bounds.iter().enumerate() {
        let fs = &flat[s as usize..e as usize];
        for i in 0..fs.len() {
            for j in i + 1..fs.len() {
                if let Some((start, filled)) = runs.get_mut(&pair(fs[i], fs[j])) {
                    holders[(*start + *filled) as usize] = p as u32;
                    *filled += 1;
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
    let mut candidates: Vec<u32> = Vec::new();
    while let Some((c, std::cmp::Reverse(k))) = heap.pop() {
        // An entry is pushed when a count grows; one whose count has
        // shrunk since is pushed again with its count (so every pair keeps
        // an entry at least as large as its count, and the largest entry
        // whose count is current is the pair in the most products).
        match count.get(&k).copied() {
            Some(now) if now == c && c >= 2 => {}
            Some(now) if now < c && now >= 2 => {
                heap.push((now, std::cmp::Reverse(k)));
                continue;
            }
            _ => continue,
        }
        let v = base + pairs.len() as u32;
        let (a, b) = ((k >> 32) as u32, k as u32);
        pairs.push((a, b));
        candidates.clear();
        if b >= base {
            candidates.extend_from_slice(&within[(b - base) as usize]);
        } else if let Some(&(start, filled)) = runs.get(&k) {
            candidates.extend_from_slice(&holders[start as usize..(start + filled) as usize]);
        }
        let mut went = Vec::with_capacity(candidates.len());
        for &p in &candidates {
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
            coded[c as usize]
        } else {
            Key::Pair(c - base)
        }
    };
    let mut factors = Vec::with_capacity(flat.len());
    let mut out_ends = Vec::with_capacity(bounds.len());
    for &(s, e) in &bounds {
        factors.extend(
            (flat[s as usize..e as usize].iter())
                .filter(|&&c| c != GONE)
                .map(|&c| key(c)),
        );
        out_ends.push(factors.len() as u32);
    }
    Shared {
        pairs: pairs.iter().map(|&(a, b)| (key(a), key(b))).collect(),
        factors,
        ends: out_ends,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_pairs_and_pairs_of_pairs() {
        let n = Key::Node;
        // a b c x, a b c y, a b z: (a, b) in three, then (ab, c) in two.
        let products = [
            vec![n(1), n(2), n(3), n(10)],
            vec![n(1), n(2), n(3), n(11)],
            vec![n(1), n(2), n(12)],
            vec![n(4), n(5)],
        ];
        let keys: Vec<Key> = products.iter().flatten().copied().collect();
        let ends: Vec<u32> = (products.iter())
            .scan(0, |end, p| {
                *end += p.len() as u32;
                Some(*end)
            })
            .collect();
        let s = share(&keys, &ends);
        assert_eq!(s.pairs, [(n(1), n(2)), (n(3), Key::Pair(0))]);
        let rewritten: Vec<&[Key]> = (0..products.len()).map(|p| s.product(p)).collect();
        assert_eq!(
            rewritten,
            [
                &[Key::Pair(1), n(10)][..],
                &[Key::Pair(1), n(11)],
                &[Key::Pair(0), n(12)],
                &[n(4), n(5)],
            ]
        );
    }
}
