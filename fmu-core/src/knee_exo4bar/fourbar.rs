//! The four-bar linkage of KneeExo4Bar, solved exactly.
//!
//! # Frame and angles
//! The linkage is described in its frame link's coordinates: origin at the crank pivot O2 (the
//! hip axis), x' along the frame link towards the rocker pivot O4 (the knee axis) at (d, 0), y'
//! the x' axis turned +90° (counter-clockwise). For a thigh hanging straight down, x' points down
//! and y' forward. All angles are measured from +x' and are counter-clockwise positive, so an
//! angle in this frame plus the frame's absolute direction is an absolute angle.
//!
//! - crank (link 1, length a): O2 → A, angle φ (the independent coordinate);
//! - coupler (link 2, length b): A → B, angle χ(φ);
//! - rocker (link 3, length c): O4 → B, angle ψ(φ).
//!
//! # Exact closure
//! B is the intersection of the circle of radius b about A = a·e(φ) with the circle of radius c
//! about O4 (circle–circle intersection, closed form). Of the two intersections, the one on the
//! side `branch` (+1: left of the ray A → O4, −1: right of it) is taken. For a Grashof
//! crank-rocker whose crank is the shortest link, the distance |A O4| stays inside
//! (|b − c|, b + c) for every φ, so the two intersections never merge and a fixed branch is the
//! continuous solution over any number of crank turns: the branch is fixed by continuity once,
//! at assembly. The loop closes to machine precision at every evaluation (no iteration, no
//! penalty).
//!
//! # Derivatives
//! Differentiating the loop a·e(φ) + b·e(χ) − c·e(ψ) − d·e(0) = 0 gives the closure Jacobian
//! b χ′ e⊥(χ) − c ψ′ e⊥(ψ) = −a e⊥(φ), solved in closed form:
//! ψ′ = a sin(χ − φ) / (c sin(χ − ψ)), χ′ = a sin(φ − ψ) / (b sin(ψ − χ));
//! differentiating again, b χ″ e⊥(χ) − c ψ″ e⊥(ψ) = R with R = a e(φ) + b χ′² e(χ) − c ψ′² e(ψ),
//! so ψ″ = −R·e(χ) / (c sin(χ − ψ)) and χ″ = R·e(ψ) / (b sin(ψ − χ)). The denominators vanish only
//! at a toggle of the transmission angle μ = |ψ − χ| (0 or 180°), which a Grashof crank-rocker
//! driven from its crank never reaches.

use std::f64::consts::PI;

use nalgebra::Vector2;

/// Number of links of the four-bar, frame included (Grübler's n).
pub const FOURBAR_LINKS: i32 = 4;
/// Number of lower pairs (revolute joints) of the four-bar (Grübler's l).
pub const FOURBAR_LOWER_PAIRS: i32 = 4;
/// Number of higher pairs of the four-bar (Grübler's h).
pub const FOURBAR_HIGHER_PAIRS: i32 = 0;

/// Grübler's (Kutzbach's planar) mobility F = 3 (n − 1) − 2 l − h for n links (frame included),
/// l lower pairs and h higher pairs (the seed's equation 1).
pub fn grubler(links: i32, lower_pairs: i32, higher_pairs: i32) -> i32 {
    3 * (links - 1) - 2 * lower_pairs - higher_pairs
}

/// Unit vector at angle `a` (rad) from +x', counter-clockwise.
#[inline]
pub fn e(a: f64) -> Vector2<f64> {
    let (s, c) = a.sin_cos();
    Vector2::new(c, s)
}

/// Unit vector at angle `a + π/2`.
#[inline]
pub fn e_perp(a: f64) -> Vector2<f64> {
    let (s, c) = a.sin_cos();
    Vector2::new(-s, c)
}

/// Wraps an angle in rad to (−π, π].
#[inline]
pub fn wrap(a: f64) -> f64 {
    let mut w = a.rem_euclid(2.0 * PI);
    if w > PI {
        w -= 2.0 * PI;
    }
    w
}

/// Grashof class of a four-bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GrashofClass {
    /// s + l < p + q and the crank is the shortest link: the crank turns fully, the rocker
    /// oscillates.
    CrankRocker,
    /// Grashof, but the shortest link is not the crank (double crank or double rocker).
    OtherGrashof,
    /// s + l = p + q: change point (the linkage can fold flat).
    ChangePoint,
    /// s + l > p + q: no link turns fully.
    NonGrashof,
}

/// Link lengths (m) and assembly branch of a four-bar.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FourBar {
    /// Crank length a (O2 → A) in m.
    pub crank: f64,
    /// Coupler length b (A → B) in m.
    pub coupler: f64,
    /// Rocker length c (O4 → B) in m.
    pub rocker: f64,
    /// Frame length d (O2 → O4) in m.
    pub frame: f64,
    /// Assembly branch, +1 or −1: the side of the ray A → O4 on which B lies.
    pub branch: f64,
}

/// The exact closure at one crank angle, with its first and second derivatives with respect to
/// the crank angle φ. Angles in rad in the frame-link coordinates; points in m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closure {
    /// Crank angle φ.
    pub phi: f64,
    /// Rocker angle ψ(φ), in (−π, π].
    pub psi: f64,
    /// Coupler angle χ(φ), in (−π, π].
    pub chi: f64,
    /// dψ/dφ (1): the velocity ratio ω_rocker / ω_crank relative to the frame.
    pub dpsi: f64,
    /// dχ/dφ (1).
    pub dchi: f64,
    /// d²ψ/dφ² (1/rad).
    pub ddpsi: f64,
    /// d²χ/dφ² (1/rad).
    pub ddchi: f64,
    /// Crank tip A in frame coordinates (m).
    pub a: Vector2<f64>,
    /// Coupler–rocker joint B in frame coordinates (m).
    pub b: Vector2<f64>,
    /// e(φ), e(χ) and e(ψ): the links' unit vectors in frame coordinates, from the cosines and
    /// sines the solve computes anyway (the dynamics turn them into absolute directions without
    /// further trigonometry).
    pub e_phi: Vector2<f64>,
    /// e(χ).
    pub e_chi: Vector2<f64>,
    /// e(ψ).
    pub e_psi: Vector2<f64>,
}

impl Closure {
    /// Transmission angle μ in rad: the angle between coupler and rocker at B, in [0, π]. A toggle
    /// (the linkage locks when driven from the crank) is μ = 0 or π.
    pub fn transmission_angle(&self) -> f64 {
        wrap(self.psi - self.chi).abs()
    }
}

/// The two limit (toggle) positions of the rocker of a crank-rocker: the crank and the coupler
/// are collinear and the rocker is at an extreme of its swing. Angles in rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitPositions {
    /// Crank angle where the rocker angle is largest (crank and coupler folded or stretched,
    /// depending on the branch).
    pub phi_at_psi_max: f64,
    /// The largest rocker angle.
    pub psi_max: f64,
    /// Crank angle where the rocker angle is smallest.
    pub phi_at_psi_min: f64,
    /// The smallest rocker angle.
    pub psi_min: f64,
}

impl FourBar {
    /// Link lengths sorted: (shortest, longest, the other two summed).
    fn sorted(&self) -> (f64, f64, f64) {
        let mut l = [self.crank, self.coupler, self.rocker, self.frame];
        l.sort_by(|x, y| x.partial_cmp(y).unwrap_or(std::cmp::Ordering::Equal));
        (l[0], l[3], l[1] + l[2])
    }

    /// The Grashof class.
    pub fn grashof(&self) -> GrashofClass {
        let (s, l, pq) = self.sorted();
        let tol = 1e-12 * l;
        if (s + l - pq).abs() <= tol {
            GrashofClass::ChangePoint
        } else if s + l > pq {
            GrashofClass::NonGrashof
        } else if self.crank <= s {
            GrashofClass::CrankRocker
        } else {
            GrashofClass::OtherGrashof
        }
    }

    /// The Grashof margin (p + q) − (s + l) in m: positive for a Grashof linkage.
    pub fn grashof_margin(&self) -> f64 {
        let (s, l, pq) = self.sorted();
        pq - (s + l)
    }

    /// Solves the closure exactly at crank angle `phi` (rad) on the linkage's branch. Valid for
    /// a Grashof crank-rocker at every φ; for other linkages the result is NaN where the loop
    /// cannot close.
    pub fn solve(&self, phi: f64) -> Closure {
        self.solve_with(phi, true)
    }

    /// [`FourBar::solve`], with the angles ψ and χ themselves (two atan2) only when `angles`;
    /// without, `psi` and `chi` are NaN and everything else is the same (the equations of
    /// motion need the link directions and the derivatives, not the angles).
    #[inline]
    pub fn solve_with(&self, phi: f64, angles: bool) -> Closure {
        let (a, b, c, d) = (self.crank, self.coupler, self.rocker, self.frame);
        let e_phi = e(phi);
        let pa = e_phi * a;
        let o4 = Vector2::new(d, 0.0);
        let dv = o4 - pa;
        let dist = dv.norm();
        let u = dv / dist;
        let n = Vector2::new(-u.y, u.x);
        // Along u from A: x = (b² − c² + e²) / (2e); across: h = sqrt(b² − x²).
        let x = (b * b - c * c + dist * dist) / (2.0 * dist);
        let h = (b * b - x * x).sqrt();
        let pb = pa + u * x + n * (self.branch * h);
        let (psi, chi) = if angles {
            ((pb.y).atan2(pb.x - d), (pb.y - pa.y).atan2(pb.x - pa.x))
        } else {
            (f64::NAN, f64::NAN)
        };
        // The links' directions from the joints, and the sines of the angles between them as
        // cross products (sin(β − α) = e(α) × e(β)).
        let e_chi = (pb - pa) / b;
        let e_psi = (pb - o4) / c;
        let cross = |u: Vector2<f64>, v: Vector2<f64>| u.x * v.y - u.y * v.x;
        let s_cp = cross(e_psi, e_chi); // sin(χ − ψ), zero only at a toggle
        let dpsi = a * cross(e_phi, e_chi) / (c * s_cp);
        let dchi = a * cross(e_psi, e_phi) / (b * (-s_cp));
        let r = e_phi * a + e_chi * (b * dchi * dchi) - e_psi * (c * dpsi * dpsi);
        let ddpsi = -r.dot(&e_chi) / (c * s_cp);
        let ddchi = r.dot(&e_psi) / (b * (-s_cp));
        Closure {
            phi,
            psi,
            chi,
            dpsi,
            dchi,
            ddpsi,
            ddchi,
            a: pa,
            b: pb,
            e_phi,
            e_chi,
            e_psi,
        }
    }

    /// Loop-closure residual at a solved closure: the largest of | |B − A| − b | and
    /// | |B − O4| − c |, in m (zero up to rounding).
    pub fn residual(&self, cl: &Closure) -> f64 {
        let o4 = Vector2::new(self.frame, 0.0);
        let r1 = ((cl.b - cl.a).norm() - self.coupler).abs();
        let r2 = ((cl.b - o4).norm() - self.rocker).abs();
        // The angles must describe the same points.
        let r3 = (cl.a + e(cl.chi) * self.coupler - cl.b).norm();
        let r4 = (o4 + e(cl.psi) * self.rocker - cl.b).norm();
        r1.max(r2).max(r3).max(r4)
    }

    /// The rocker's limit positions, in closed form: where crank and coupler are collinear,
    /// |O2 B| = b ± a and the triangle O2 O4 B gives the rocker angle. Only meaningful for a
    /// crank-rocker.
    pub fn limit_positions(&self) -> LimitPositions {
        let (a, b, c, d) = (self.crank, self.coupler, self.rocker, self.frame);
        let at = |r: f64, stretched: bool| {
            // Interior angle at O4 between O4 → O2 and O4 → B.
            let cos_o4 = ((d * d + c * c - r * r) / (2.0 * d * c)).clamp(-1.0, 1.0);
            let ang = cos_o4.acos();
            let psi = self.branch * (PI - ang);
            let pb = Vector2::new(d, 0.0) + e(psi) * c;
            let dir = pb.y.atan2(pb.x);
            let phi = if stretched { dir } else { wrap(dir + PI) };
            (phi, psi)
        };
        let (phi_s, psi_s) = at(b + a, true);
        let (phi_f, psi_f) = at(b - a, false);
        if psi_s > psi_f {
            LimitPositions {
                phi_at_psi_max: phi_s,
                psi_max: psi_s,
                phi_at_psi_min: phi_f,
                psi_min: psi_f,
            }
        } else {
            LimitPositions {
                phi_at_psi_max: phi_f,
                psi_max: psi_f,
                phi_at_psi_min: phi_s,
                psi_min: psi_s,
            }
        }
    }

    /// The crank angle (rad) that puts the rocker at angle `psi` (rad), on the stroke where
    /// dψ/dφ has the sign of `stroke` (+1 or −1): the inverse closure, again a circle–circle
    /// intersection (A on the circle of radius a about O2 and of radius b about B). `None` if
    /// `psi` is outside the rocker's swing.
    pub fn crank_angle_for_rocker(&self, psi: f64, stroke: f64) -> Option<f64> {
        let (a, b, c, d) = (self.crank, self.coupler, self.rocker, self.frame);
        let pb = Vector2::new(d, 0.0) + e(psi) * c;
        let dist = pb.norm();
        if !(dist > (b - a).abs() && dist < a + b) {
            return None;
        }
        let u = pb / dist;
        let n = Vector2::new(-u.y, u.x);
        let x = (a * a - b * b + dist * dist) / (2.0 * dist);
        let h = (a * a - x * x).max(0.0).sqrt();
        for side in [1.0, -1.0] {
            let pa = u * x + n * (side * h);
            let phi = pa.y.atan2(pa.x);
            let cl = self.solve(phi);
            if (wrap(cl.psi - psi)).abs() < 1e-9 && cl.dpsi * stroke > 0.0 {
                return Some(phi);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design() -> FourBar {
        FourBar {
            crank: 0.06,
            coupler: 0.40,
            rocker: 0.10,
            frame: 0.4008,
            branch: 1.0,
        }
    }

    #[test]
    fn grubler_gives_one_degree_of_freedom() {
        assert_eq!(
            grubler(FOURBAR_LINKS, FOURBAR_LOWER_PAIRS, FOURBAR_HIGHER_PAIRS),
            1
        );
        // A five-bar with five revolutes has two, a triangle none.
        assert_eq!(grubler(5, 5, 0), 2);
        assert_eq!(grubler(3, 3, 0), 0);
    }

    #[test]
    fn grashof_classes() {
        assert_eq!(design().grashof(), GrashofClass::CrankRocker);
        let fb = FourBar {
            crank: 0.3,
            coupler: 0.12,
            rocker: 0.2,
            frame: 0.4008,
            branch: 1.0,
        };
        assert_eq!(fb.grashof(), GrashofClass::NonGrashof);
        let fb = FourBar {
            crank: 0.3,
            coupler: 0.1,
            rocker: 0.3,
            frame: 0.1,
            branch: 1.0,
        };
        assert_eq!(fb.grashof(), GrashofClass::ChangePoint);
        let fb = FourBar {
            crank: 0.3,
            coupler: 0.35,
            rocker: 0.2,
            frame: 0.1,
            branch: 1.0,
        };
        assert_eq!(fb.grashof(), GrashofClass::OtherGrashof);
    }

    #[test]
    fn closure_is_exact_over_a_full_turn_on_both_branches() {
        for branch in [1.0, -1.0] {
            let mut fb = design();
            fb.branch = branch;
            let mut worst: f64 = 0.0;
            for k in 0..=3600 {
                let phi = -PI + k as f64 * (2.0 * PI / 3600.0);
                let cl = fb.solve(phi);
                worst = worst.max(fb.residual(&cl));
                let mu = cl.transmission_angle();
                assert!(mu > 0.5 && mu < PI - 0.5, "toggle near phi {phi}: mu {mu}");
            }
            assert!(worst < 1e-15, "closure residual {worst} m");
        }
    }

    /// Fourth-order central difference of `f` at `x` with step `h`.
    fn d4(f: impl Fn(f64) -> f64, x: f64, h: f64) -> f64 {
        (-f(x + 2.0 * h) + 8.0 * f(x + h) - 8.0 * f(x - h) + f(x - 2.0 * h)) / (12.0 * h)
    }

    #[test]
    fn jacobian_and_its_derivative_match_finite_differences() {
        let fb = design();
        for k in 0..360 {
            let phi = -PI + k as f64 * (2.0 * PI / 360.0) + 0.013;
            let cl = fb.solve(phi);
            // Unwrapped around the point, so that the difference never crosses ±π.
            let psi = |x: f64| cl.psi + wrap(fb.solve(x).psi - cl.psi);
            let chi = |x: f64| cl.chi + wrap(fb.solve(x).chi - cl.chi);
            let h = 1e-3;
            assert!((d4(psi, phi, h) - cl.dpsi).abs() < 1e-10, "dpsi at {phi}");
            assert!((d4(chi, phi, h) - cl.dchi).abs() < 1e-10, "dchi at {phi}");
            let dpsi = |x: f64| fb.solve(x).dpsi;
            let dchi = |x: f64| fb.solve(x).dchi;
            assert!((d4(dpsi, phi, h) - cl.ddpsi).abs() < 1e-9, "ddpsi at {phi}");
            assert!((d4(dchi, phi, h) - cl.ddchi).abs() < 1e-9, "ddchi at {phi}");
        }
    }

    #[test]
    fn limit_positions_are_the_extremes_of_the_swing() {
        for branch in [1.0, -1.0] {
            let mut fb = design();
            fb.branch = branch;
            let lim = fb.limit_positions();
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for k in 0..36000 {
                let cl = fb.solve(-PI + k as f64 * (2.0 * PI / 36000.0));
                lo = lo.min(cl.psi);
                hi = hi.max(cl.psi);
            }
            assert!((hi - lim.psi_max).abs() < 1e-6 && (lo - lim.psi_min).abs() < 1e-6);
            let at_max = fb.solve(lim.phi_at_psi_max);
            let at_min = fb.solve(lim.phi_at_psi_min);
            assert!((at_max.psi - lim.psi_max).abs() < 1e-12);
            assert!((at_min.psi - lim.psi_min).abs() < 1e-12);
            assert!(at_max.dpsi.abs() < 1e-9 && at_min.dpsi.abs() < 1e-9);
        }
    }

    #[test]
    fn inverse_closure_finds_the_crank_angle_on_each_stroke() {
        let fb = design();
        let lim = fb.limit_positions();
        for k in 1..20 {
            let psi = lim.psi_min + (lim.psi_max - lim.psi_min) * k as f64 / 20.0;
            for stroke in [1.0, -1.0] {
                let phi = fb.crank_angle_for_rocker(psi, stroke).unwrap();
                let cl = fb.solve(phi);
                assert!((cl.psi - psi).abs() < 1e-12 && cl.dpsi * stroke > 0.0);
            }
        }
        assert!(fb.crank_angle_for_rocker(lim.psi_max + 0.01, 1.0).is_none());
    }
}
