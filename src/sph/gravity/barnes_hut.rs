//! Barnes–Hut octree with monopole + quadrupole moments (Barnes & Hut 1986; quadrupole and the
//! "ℓ/θ + δ" opening rule as in Salmon & Warren 1994 and GADGET-2, Springel 2005).
//!
//! The tree is built sequentially (cheap next to the walk) and stored flat: the children of a
//! node are contiguous, and every node records the node to visit after its subtree, so the walk
//! is a stackless loop. Each target walks the tree on its own, in a fixed order, which makes the
//! result independent of the number of threads.

use rayon::prelude::*;

use super::{GravitySettings, add_softened};

/// Largest number of particles kept in a leaf.
const LEAF_SIZE: usize = 8;
/// Nodes deeper than this become leaves whatever their count (coincident particles).
const MAX_DEPTH: u32 = 48;
/// Marks "no next node": the walk is over.
const NONE: u32 = u32::MAX;

/// One cubic cell of the tree.
#[derive(Clone, Debug)]
struct Node {
    /// Geometric centre of the cube.
    centre: [f64; 3],
    /// Side length ℓ.
    side: f64,
    /// Total mass.
    mass: f64,
    /// Centre of mass.
    com: [f64; 3],
    /// Traceless quadrupole about the centre of mass, Q = Σ m(3xxᵀ − |x|²I), stored as
    /// (xx, yy, zz, xy, xz, yz).
    quad: [f64; 6],
    /// Largest distance from the centre of mass to a particle of the node.
    bmax: f64,
    /// |com − centre|, the δ of the opening rule.
    delta: f64,
    /// First particle (in tree order) and number of particles.
    first: u32,
    count: u32,
    /// First child and number of children (0 for a leaf).
    first_child: u32,
    n_children: u32,
    /// Node to visit after this one's subtree.
    next: u32,
}

/// A Barnes–Hut octree over a fixed set of source particles.
#[derive(Clone, Debug)]
pub struct Octree {
    nodes: Vec<Node>,
    /// Source positions and masses, reordered so that every node's particles are contiguous.
    pos: Vec<[f64; 3]>,
    mass: Vec<f64>,
}

impl Octree {
    /// Builds the tree of the sources `pos` (m) with masses `mass` (kg).
    ///
    /// # Panics
    /// If `pos` and `mass` differ in length (a caller bug, not user input).
    pub fn build(pos: &[[f64; 3]], mass: &[f64]) -> Octree {
        assert_eq!(
            pos.len(),
            mass.len(),
            "positions and masses differ in length"
        );
        let mut tree = Octree {
            nodes: Vec::new(),
            pos: Vec::new(),
            mass: Vec::new(),
        };
        if pos.is_empty() {
            return tree;
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for x in pos {
            for k in 0..3 {
                lo[k] = lo[k].min(x[k]);
                hi[k] = hi[k].max(x[k]);
            }
        }
        let centre = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
        let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
        // Slightly enlarged so no particle sits exactly on the outer faces; a positive side
        // even for a single particle.
        let side = if extent > 0.0 {
            extent * (1.0 + 1e-9)
        } else {
            1.0
        };

        let mut order: Vec<usize> = (0..pos.len()).collect();
        let mut scratch = vec![0usize; pos.len()];
        tree.nodes
            .push(Node::empty(centre, side, 0, pos.len(), NONE));
        tree.split(0, 0, pos, &mut order, &mut scratch);
        tree.pos = order.iter().map(|&i| pos[i]).collect();
        tree.mass = order.iter().map(|&i| mass[i]).collect();
        for node in 0..tree.nodes.len() {
            tree.moments(node);
        }
        tree
    }

    /// Number of nodes (for diagnostics and tests).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Accelerations (m/s²) and potentials (J/kg) at the points `pos` due to the tree's
    /// sources. The targets may be the sources themselves (a source at exactly a target's
    /// position is skipped) or any other points. Parallel over targets.
    pub fn accelerations(
        &self,
        pos: &[[f64; 3]],
        s: &GravitySettings,
    ) -> (Vec<[f64; 3]>, Vec<f64>) {
        // Walk the targets in Z-order (Morton order) of the root cube: consecutive targets then
        // visit nearly the same nodes, which keeps those in cache. Each target's sum is
        // unaffected, and the results are put back in input order.
        let order = self.morton_order(pos);
        let walked: Vec<([f64; 3], f64)> = order
            .par_iter()
            .map(|&i| {
                let (acc, pot) = self.walk(&pos[i], s);
                ([s.g * acc[0], s.g * acc[1], s.g * acc[2]], s.g * pot)
            })
            .collect();
        let mut acc = vec![[0.0; 3]; pos.len()];
        let mut pot = vec![0.0; pos.len()];
        for (&i, (a, p)) in order.iter().zip(walked) {
            acc[i] = a;
            pot[i] = p;
        }
        (acc, pot)
    }

    /// Indices of `pos` sorted by their 63-bit Morton key in the root cube (points outside
    /// are clamped to its faces).
    fn morton_order(&self, pos: &[[f64; 3]]) -> Vec<usize> {
        let Some(root) = self.nodes.first() else {
            return (0..pos.len()).collect();
        };
        let scale = f64::from(1u32 << 21) / root.side;
        let lo = root.centre.map(|c| c - 0.5 * root.side);
        // Spreads the low 21 bits of v so that bit k moves to bit 3k.
        let spread = |v: u64| {
            let mut x = v & 0x1f_ffff;
            x = (x | (x << 32)) & 0x001f_0000_0000_ffff;
            x = (x | (x << 16)) & 0x001f_0000_ff00_00ff;
            x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
            x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
            (x | (x << 2)) & 0x1249_2492_4924_9249
        };
        let keys: Vec<u64> = pos
            .iter()
            .map(|x| {
                // `as` saturates (and maps NaN to 0), so any coordinate gives a valid cell.
                let cell = [0, 1, 2].map(|k| (((x[k] - lo[k]) * scale) as u64).min((1 << 21) - 1));
                spread(cell[0]) | (spread(cell[1]) << 1) | (spread(cell[2]) << 2)
            })
            .collect();
        let mut order: Vec<usize> = (0..pos.len()).collect();
        order.sort_unstable_by_key(|&i| keys[i]);
        order
    }

    /// Recursively subdivides node `idx` (its particles are `order[first..first + count]`).
    fn split(
        &mut self,
        idx: usize,
        depth: u32,
        pos: &[[f64; 3]],
        order: &mut [usize],
        scratch: &mut [usize],
    ) {
        let (first, count) = (
            self.nodes[idx].first as usize,
            self.nodes[idx].count as usize,
        );
        if count <= LEAF_SIZE || depth >= MAX_DEPTH {
            return;
        }
        let centre = self.nodes[idx].centre;
        let octant = |i: usize| {
            let x = pos[i];
            usize::from(x[0] >= centre[0])
                | (usize::from(x[1] >= centre[1]) << 1)
                | (usize::from(x[2] >= centre[2]) << 2)
        };
        // Stable counting sort of this node's particles by octant.
        let mut counts = [0usize; 8];
        for &i in &order[first..first + count] {
            counts[octant(i)] += 1;
        }
        let mut starts = [0usize; 8];
        for o in 1..8 {
            starts[o] = starts[o - 1] + counts[o - 1];
        }
        let mut fill = starts;
        for &i in &order[first..first + count] {
            let o = octant(i);
            scratch[first + fill[o]] = i;
            fill[o] += 1;
        }
        order[first..first + count].copy_from_slice(&scratch[first..first + count]);

        // Reserve all non-empty children contiguously, then recurse into each.
        let first_child = self.nodes.len();
        let quarter = 0.25 * self.nodes[idx].side;
        let half = 0.5 * self.nodes[idx].side;
        let occupied: Vec<usize> = (0..8).filter(|&o| counts[o] > 0).collect();
        for (k, &o) in occupied.iter().enumerate() {
            let c =
                [0, 1, 2].map(|a| centre[a] + if (o >> a) & 1 == 1 { quarter } else { -quarter });
            let next = if k + 1 < occupied.len() {
                (first_child + k + 1) as u32
            } else {
                self.nodes[idx].next
            };
            self.nodes
                .push(Node::empty(c, half, first + starts[o], counts[o], next));
        }
        self.nodes[idx].first_child = first_child as u32;
        self.nodes[idx].n_children = occupied.len() as u32;
        for k in 0..occupied.len() {
            self.split(first_child + k, depth + 1, pos, order, scratch);
        }
    }

    /// Mass, centre of mass, quadrupole and bmax of one node from its particles.
    fn moments(&mut self, idx: usize) {
        let node = &self.nodes[idx];
        let range = node.first as usize..(node.first + node.count) as usize;
        let (xs, ms) = (&self.pos[range.clone()], &self.mass[range]);
        let mass: f64 = ms.iter().sum();
        let mut com = [0.0; 3];
        for (x, &m) in xs.iter().zip(ms) {
            for k in 0..3 {
                com[k] += m * x[k];
            }
        }
        if mass > 0.0 {
            com = com.map(|c| c / mass);
        } else {
            // Massless node: use the geometric mean so bmax stays meaningful.
            com = [0, 1, 2].map(|k| xs.iter().map(|x| x[k]).sum::<f64>() / xs.len() as f64);
        }
        let mut quad = [0.0; 6];
        let mut bmax2: f64 = 0.0;
        for (x, &m) in xs.iter().zip(ms) {
            let d = [x[0] - com[0], x[1] - com[1], x[2] - com[2]];
            let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            bmax2 = bmax2.max(r2);
            quad[0] += m * (3.0 * d[0] * d[0] - r2);
            quad[1] += m * (3.0 * d[1] * d[1] - r2);
            quad[2] += m * (3.0 * d[2] * d[2] - r2);
            quad[3] += m * 3.0 * d[0] * d[1];
            quad[4] += m * 3.0 * d[0] * d[2];
            quad[5] += m * 3.0 * d[1] * d[2];
        }
        let node = &mut self.nodes[idx];
        let dc = [0, 1, 2].map(|k| com[k] - node.centre[k]);
        node.delta = (dc[0] * dc[0] + dc[1] * dc[1] + dc[2] * dc[2]).sqrt();
        node.mass = mass;
        node.com = com;
        node.quad = quad;
        node.bmax = bmax2.sqrt();
    }

    /// Sum over the tree for one target, without the factor G.
    fn walk(&self, x: &[f64; 3], s: &GravitySettings) -> ([f64; 3], f64) {
        let (mut acc, mut pot) = ([0.0; 3], 0.0);
        if self.nodes.is_empty() {
            return (acc, pot);
        }
        let eps = s.softening_m;
        let eps2 = eps * eps;
        // A non-positive or NaN θ opens every node (exact summation).
        let inv_theta = if s.opening_angle > 0.0 {
            1.0 / s.opening_angle
        } else {
            f64::INFINITY
        };
        let mut idx = 0u32;
        while idx != NONE {
            let node = &self.nodes[idx as usize];
            let r = [x[0] - node.com[0], x[1] - node.com[1], x[2] - node.com[2]];
            let d2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
            let open_dist = node.side * inv_theta + node.delta;
            // Accept as a multipole only when far by the opening rule *and* every particle is
            // outside the softening length, where the unsoftened expansion is the right one.
            let min_dist = node.bmax + eps;
            if d2 > open_dist * open_dist && d2 > min_dist * min_dist {
                add_multipole(&mut acc, &mut pot, node, r, d2);
                idx = node.next;
            } else if node.n_children == 0 {
                let range = node.first as usize..(node.first + node.count) as usize;
                for (xj, &mj) in self.pos[range.clone()].iter().zip(&self.mass[range]) {
                    let dx = [x[0] - xj[0], x[1] - xj[1], x[2] - xj[2]];
                    let r2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
                    add_softened(&mut acc, &mut pot, mj, dx, r2, eps, eps2);
                }
                idx = node.next;
            } else {
                idx = node.first_child;
            }
        }
        (acc, pot)
    }
}

impl Node {
    fn empty(centre: [f64; 3], side: f64, first: usize, count: usize, next: u32) -> Node {
        Node {
            centre,
            side,
            mass: 0.0,
            com: centre,
            quad: [0.0; 6],
            bmax: 0.0,
            delta: 0.0,
            first: first as u32,
            count: count as u32,
            first_child: 0,
            n_children: 0,
            next,
        }
    }
}

/// Monopole + quadrupole field of `node` at offset `r` = target − com (|r|² = `d2`), without G:
/// Φ = −M/d − rᵀQr/(2d⁵), a = −∇Φ = −M r/d³ + Q r/d⁵ − (5/2)(rᵀQr) r/d⁷.
#[inline]
fn add_multipole(acc: &mut [f64; 3], pot: &mut f64, node: &Node, r: [f64; 3], d2: f64) {
    let q = &node.quad;
    let qr = [
        q[0] * r[0] + q[3] * r[1] + q[4] * r[2],
        q[3] * r[0] + q[1] * r[1] + q[5] * r[2],
        q[4] * r[0] + q[5] * r[1] + q[2] * r[2],
    ];
    let rqr = r[0] * qr[0] + r[1] * qr[1] + r[2] * qr[2];
    let inv_d = 1.0 / d2.sqrt();
    let inv_d2 = inv_d * inv_d;
    let inv_d3 = inv_d * inv_d2;
    let inv_d5 = inv_d3 * inv_d2;
    let radial = -node.mass * inv_d3 - 2.5 * rqr * inv_d5 * inv_d2;
    for k in 0..3 {
        acc[k] += radial * r[k] + qr[k] * inv_d5;
    }
    *pot -= node.mass * inv_d + 0.5 * rqr * inv_d5;
}

#[cfg(test)]
mod tests {
    use super::super::{G_SI, accelerations_direct};
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    const G: f64 = 6.674e-11;

    /// Uniform random points in the ellipsoid with semi-axes `ax`, seeded.
    fn random_ellipsoid(n: usize, ax: [f64; 3], seed: u64) -> Vec<[f64; 3]> {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut out = Vec::with_capacity(n);
        while out.len() < n {
            let u: [f64; 3] = [0, 1, 2].map(|_| rng.random_range(-1.0..1.0));
            if u[0] * u[0] + u[1] * u[1] + u[2] * u[2] <= 1.0 {
                out.push([u[0] * ax[0], u[1] * ax[1], u[2] * ax[2]]);
            }
        }
        out
    }

    /// Cubic lattice of spacing `dx`, offset by dx/2 from the origin, clipped to the ellipsoid.
    fn lattice_ellipsoid(ax: [f64; 3], dx: f64) -> Vec<[f64; 3]> {
        let n = (ax.iter().cloned().fold(0.0, f64::max) / dx).ceil() as i64 + 1;
        let mut out = Vec::new();
        for i in -n..n {
            for j in -n..n {
                for k in -n..n {
                    let p = [
                        (i as f64 + 0.5) * dx,
                        (j as f64 + 0.5) * dx,
                        (k as f64 + 0.5) * dx,
                    ];
                    let s: f64 = (0..3).map(|a| (p[a] / ax[a]).powi(2)).sum();
                    if s <= 1.0 {
                        out.push(p);
                    }
                }
            }
        }
        out
    }

    /// Force errors of `a` against `a_ref`: (global √(Σ|Δa|²/Σ|a|²), per-target RMS of
    /// |Δa|/|a|), and the per-target RMS of |ΔΦ/Φ|.
    fn errors(a: &[[f64; 3]], a_ref: &[[f64; 3]], p: &[f64], p_ref: &[f64]) -> (f64, f64, f64) {
        let n = a.len() as f64;
        let (mut num, mut den, mut ea, mut ep) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..a.len() {
            let d2: f64 = (0..3).map(|k| (a[i][k] - a_ref[i][k]).powi(2)).sum();
            let r2: f64 = (0..3).map(|k| a_ref[i][k].powi(2)).sum();
            num += d2;
            den += r2;
            ea += d2 / r2;
            ep += ((p[i] - p_ref[i]) / p_ref[i]).powi(2);
        }
        ((num / den).sqrt(), (ea / n).sqrt(), (ep / n).sqrt())
    }

    #[test]
    fn tree_matches_direct_summation() {
        let pos = random_ellipsoid(4000, [100.0, 80.0, 60.0], 7);
        let mut rng = StdRng::seed_from_u64(8);
        let mass: Vec<f64> = pos.iter().map(|_| rng.random_range(0.5e6..1.5e6)).collect();
        let s = GravitySettings {
            opening_angle: 0.5,
            softening_m: 1.0,
            g: G,
            ..Default::default()
        };
        let (a_ref, p_ref) = accelerations_direct(&pos, &mass, &s);
        let tree = Octree::build(&pos, &mass);
        let (a, p) = tree.accelerations(&pos, &s);
        let (eg, ea, ep) = errors(&a, &a_ref, &p, &p_ref);
        eprintln!("θ = 0.5: force error global {eg:.3e}, per-particle RMS {ea:.3e}; Φ {ep:.3e}");
        assert!(eg < 1e-3, "global RMS force error {eg}");
        // Per particle the error is larger where |a| is small (near the centre).
        assert!(ea < 1.5e-3, "per-particle RMS force error {ea}");
        assert!(ep < 1e-4, "potential RMS error {ep}");
        // θ → exact summation when every node is opened.
        let exact = GravitySettings {
            opening_angle: 1e-9,
            ..s
        };
        let (a, p) = tree.accelerations(&pos, &exact);
        let (eg, ea, ep) = errors(&a, &a_ref, &p, &p_ref);
        assert!(eg < 1e-12 && ea < 1e-12 && ep < 1e-12, "{eg} {ea} {ep}");
    }

    #[test]
    fn thread_count_does_not_change_results() {
        let pos = random_ellipsoid(3000, [50.0, 50.0, 30.0], 11);
        let mass = vec![1.0e5; pos.len()];
        let s = GravitySettings {
            softening_m: 0.5,
            ..GravitySettings::default()
        };
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| Octree::build(&pos, &mass).accelerations(&pos, &s))
        };
        let one = run(1);
        let three = run(3);
        assert!(one == three, "results differ between 1 and 3 threads");
    }

    /// Ferrers/Chandrasekhar coefficients of a homogeneous ellipsoid: Φ_in(x) =
    /// −πGρ(I0 − Σ A_i x_i²), with I0 = abc∫₀^∞du/Δ and A_i = abc∫₀^∞du/((a_i² + u)Δ),
    /// Δ = √((a² + u)(b² + u)(c² + u)). Substituting u = L²(1/t² − 1) maps (0, ∞) to (0, 1]
    /// with smooth integrands; midpoint rule.
    fn ferrers(ax: [f64; 3]) -> (f64, [f64; 3]) {
        let l = ax.iter().cloned().fold(0.0, f64::max);
        let abc = ax[0] * ax[1] * ax[2];
        let n = 20_000;
        let (mut i0, mut ai) = (0.0, [0.0; 3]);
        for k in 0..n {
            let t = (k as f64 + 0.5) / n as f64;
            let u = l * l * (1.0 / (t * t) - 1.0);
            let du_dt = 2.0 * l * l / (t * t * t);
            let s = [0, 1, 2].map(|a| ax[a] * ax[a] + u);
            let delta = (s[0] * s[1] * s[2]).sqrt();
            let w = du_dt / delta / n as f64;
            i0 += w;
            for a in 0..3 {
                ai[a] += w / s[a];
            }
        }
        (abc * i0, ai.map(|v| abc * v))
    }

    #[test]
    fn ferrers_quadrature_reduces_to_sphere() {
        let (i0, ai) = ferrers([50.0; 3]);
        assert!((i0 - 2.0 * 2500.0).abs() / 5000.0 < 1e-8, "{i0}");
        for a in ai {
            assert!((a - 2.0 / 3.0).abs() < 1e-8, "{a}");
        }
    }

    #[test]
    fn homogeneous_sphere_potential_and_escape_speed() {
        let (r_s, rho) = (75.0, 2400.0);
        let dx = 4.0;
        let pos = lattice_ellipsoid([r_s; 3], dx);
        let m_total = rho * 4.0 / 3.0 * std::f64::consts::PI * r_s.powi(3);
        let mass = vec![m_total / pos.len() as f64; pos.len()];
        let s = GravitySettings {
            opening_angle: 0.5,
            softening_m: dx,
            g: G,
            ..Default::default()
        };
        let tree = Octree::build(&pos, &mass);
        // Interior targets away from lattice sites (random points with r < 0.8R).
        let targets = random_ellipsoid(300, [0.8 * r_s; 3], 5);
        let (_, pot) = tree.accelerations(&targets, &s);
        let mut worst: f64 = 0.0;
        for (x, p) in targets.iter().zip(&pot) {
            let r2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
            let exact = -2.0 / 3.0 * std::f64::consts::PI * G * rho * (3.0 * r_s * r_s - r2);
            worst = worst.max(((p - exact) / exact).abs());
        }
        eprintln!(
            "sphere: N = {}, worst interior Φ error {worst:.2e}",
            pos.len()
        );
        assert!(worst < 5e-3, "interior potential error {worst}");
        // Escape speed from the surface, √(2|Φ(R)|) = √(2GM/R).
        let surface: Vec<[f64; 3]> = random_ellipsoid(100, [1.0; 3], 6)
            .iter()
            .map(|u| {
                let n = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
                u.map(|c| c / n * r_s)
            })
            .collect();
        let (_, pot) = tree.accelerations(&surface, &s);
        let v_exact = (2.0 * G * m_total / r_s).sqrt();
        let worst_v = pot
            .iter()
            .map(|p| ((2.0 * p.abs()).sqrt() - v_exact).abs() / v_exact)
            .fold(0.0, f64::max);
        eprintln!("sphere: v_esc = {v_exact:.4} m/s, worst surface error {worst_v:.2e}");
        assert!(worst_v < 5e-3, "surface escape speed error {worst_v}");
    }

    #[test]
    fn homogeneous_triaxial_ellipsoid_potential() {
        let (ax, rho) = ([90.0, 75.0, 55.0], 2400.0);
        let dx = 3.5;
        let pos = lattice_ellipsoid(ax, dx);
        let m_total = rho * 4.0 / 3.0 * std::f64::consts::PI * ax[0] * ax[1] * ax[2];
        let mass = vec![m_total / pos.len() as f64; pos.len()];
        let s = GravitySettings {
            opening_angle: 0.5,
            softening_m: dx,
            g: G,
            ..Default::default()
        };
        let tree = Octree::build(&pos, &mass);
        let (i0, ai) = ferrers(ax);
        let mut targets = vec![
            [0.0; 3],
            [45.0, 0.0, 0.0],
            [0.0, 37.5, 0.0],
            [0.0, 0.0, 27.5],
        ];
        targets.extend(random_ellipsoid(200, ax.map(|a| 0.7 * a), 9));
        let (_, pot) = tree.accelerations(&targets, &s);
        let mut worst: f64 = 0.0;
        for (x, p) in targets.iter().zip(&pot) {
            let quad: f64 = (0..3).map(|a| ai[a] * x[a] * x[a]).sum();
            let exact = -std::f64::consts::PI * G * rho * (i0 - quad);
            worst = worst.max(((p - exact) / exact).abs());
        }
        eprintln!(
            "ellipsoid: N = {}, worst interior Φ error {worst:.2e}",
            pos.len()
        );
        assert!(worst < 5e-3, "interior potential error {worst}");
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        let s = GravitySettings::default();
        let empty = Octree::build(&[], &[]);
        let (a, p) = empty.accelerations(&[[1.0, 2.0, 3.0]], &s);
        assert_eq!((a[0], p[0]), ([0.0; 3], 0.0));
        // Many coincident particles: the depth limit ends the subdivision.
        let pos = vec![[1.0, 1.0, 1.0]; 50];
        let mass = vec![1.0; 50];
        let tree = Octree::build(&pos, &mass);
        let (a, p) = tree.accelerations(&[[1.0, 1.0, 1.0], [2.0, 1.0, 1.0]], &s);
        assert_eq!((a[0], p[0]), ([0.0; 3], 0.0));
        assert!((a[1][0] + G_SI * 50.0).abs() < 1e-20 && (p[1] + G_SI * 50.0).abs() < 1e-20);
    }

    /// Timing of a 10⁵-particle build + walk (run with `--ignored --nocapture`).
    #[test]
    #[ignore = "timing, not a check"]
    fn time_1e5_build_and_walk() {
        let pos = random_ellipsoid(100_000, [90.0, 85.0, 60.0], 1);
        let mass = vec![1.0e6; pos.len()];
        let s = GravitySettings {
            softening_m: 0.5,
            ..GravitySettings::default()
        };
        let t0 = std::time::Instant::now();
        let tree = Octree::build(&pos, &mass);
        let t1 = std::time::Instant::now();
        let (a, _) = tree.accelerations(&pos, &s);
        let t2 = std::time::Instant::now();
        eprintln!(
            "N = 1e5: build {:.3} s ({} nodes), walk {:.3} s on {} threads (a[0] = {:?})",
            (t1 - t0).as_secs_f64(),
            tree.node_count(),
            (t2 - t1).as_secs_f64(),
            rayon::current_num_threads(),
            a[0]
        );
    }
}
