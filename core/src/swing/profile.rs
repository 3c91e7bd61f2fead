//! The polynomials of a swing (docs/theory.md §2.6): quintics between boundary states (S1) and
//! the two-piece vertical profile through the apex (S3)–(S4).

/// Position, velocity and acceleration of one coordinate at one instant (units of the
/// coordinate: \[m\], [m/s], [m/s²] for a position, \[rad\], [rad/s], [rad/s²] for the yaw).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct State1 {
    /// Value.
    pub p: f64,
    /// First time derivative.
    pub v: f64,
    /// Second time derivative.
    pub a: f64,
}

impl State1 {
    /// At rest at `p`: zero velocity and acceleration.
    pub const fn rest(p: f64) -> State1 {
        State1 { p, v: 0.0, a: 0.0 }
    }
}

/// A quintic q(τ) = Σ cₖ τᵏ, τ = t − `start` \[s\], the unique polynomial of degree 5 with given
/// value, velocity and acceleration at both ends of [`start`, `start` + T] (S1).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Quintic {
    /// Time \[s\] of τ = 0 (trajectory time).
    pub start: f64,
    /// c₀ … c₅ (units of the coordinate per sᵏ).
    pub c: [f64; 6],
}

impl Quintic {
    /// The quintic from `from` at `start` to `to` at `start + duration` (S1); `duration` > 0.
    pub fn between(start: f64, duration: f64, from: State1, to: State1) -> Quintic {
        let t = duration;
        let (t2, t3) = (t * t, t * t * t);
        let h = to.p - from.p;
        let (v0, v1, a0, a1) = (from.v, to.v, from.a, to.a);
        Quintic {
            start,
            c: [
                from.p,
                v0,
                0.5 * a0,
                (20.0 * h - (8.0 * v1 + 12.0 * v0) * t - (3.0 * a0 - a1) * t2) / (2.0 * t3),
                (-30.0 * h + (14.0 * v1 + 16.0 * v0) * t + (3.0 * a0 - 2.0 * a1) * t2)
                    / (2.0 * t3 * t),
                (12.0 * h - 6.0 * (v1 + v0) * t + (a1 - a0) * t2) / (2.0 * t3 * t2),
            ],
        }
    }

    /// The rest-to-rest quintic (S1) from `p0` at `start` to `p1` at `start + duration`:
    /// p0 + (p1 − p0)(10τ³ − 15τ⁴ + 6τ⁵), τ = (t − start)/T, as coefficients; `duration` > 0.
    pub fn rest_to_rest(start: f64, duration: f64, p0: f64, p1: f64) -> Quintic {
        let inv = 1.0 / duration;
        let d3 = (p1 - p0) * inv * inv * inv;
        Quintic {
            start,
            c: [
                p0,
                0.0,
                0.0,
                10.0 * d3,
                -15.0 * d3 * inv,
                6.0 * d3 * inv * inv,
            ],
        }
    }

    /// Constant `p` from `start` on.
    pub fn constant(start: f64, p: f64) -> Quintic {
        Quintic {
            start,
            c: [p, 0.0, 0.0, 0.0, 0.0, 0.0],
        }
    }

    /// Value, velocity and acceleration at trajectory time `t` \[s\] (Horner's scheme).
    #[inline]
    pub fn eval(&self, t: f64) -> State1 {
        let [c0, c1, c2, c3, c4, c5] = self.c;
        let x = t - self.start;
        State1 {
            p: c0 + x * (c1 + x * (c2 + x * (c3 + x * (c4 + x * c5)))),
            v: c1 + x * (2.0 * c2 + x * (3.0 * c3 + x * (4.0 * c4 + x * 5.0 * c5))),
            a: 2.0 * c2 + x * (6.0 * c3 + x * (12.0 * c4 + x * 20.0 * c5)),
        }
    }

    /// Jerk \[unit/s³\] at trajectory time `t` \[s\].
    pub fn jerk(&self, t: f64) -> f64 {
        let [_, _, _, c3, c4, c5] = self.c;
        let x = t - self.start;
        6.0 * c3 + x * (24.0 * c4 + x * 60.0 * c5)
    }

    /// The same polynomial with its time origin moved by `shift` \[s\] (trajectory time of a
    /// walk whose origin differs by −`shift`).
    pub fn shifted(mut self, shift: f64) -> Quintic {
        self.start += shift;
        self
    }
}

/// The acceleration at the apex \[m/s²\] that makes the vertical profile the minimum-jerk one
/// (S4): piece 1 from `from` over `t1` \[s\] to the apex `apex` \[m\] (zero velocity), piece 2
/// over `t2` \[s\] to `to` (zero acceleration). Optimality is the jerk being continuous at the
/// apex; `t1`, `t2` > 0.
pub fn apex_acceleration(from: State1, apex: f64, t1: f64, t2: f64, to: State1) -> f64 {
    let (t1_2, t2_2) = (t1 * t1, t2 * t2);
    let (t1_3, t2_3) = (t1_2 * t1, t2_2 * t2);
    (20.0 * t1_3 * (to.p - apex) - 8.0 * t1_3 * t2 * to.v
        + 20.0 * t2_3 * (from.p - apex)
        + 8.0 * t1 * t2_3 * from.v
        + t1_2 * t2_3 * from.a)
        / (3.0 * t1_2 * t2_2 * (t1 + t2))
}

/// The vertical motion of a swing: up to `apex_time` piece 0, from there piece 1 (S3). Both
/// pieces start at their own `start`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vertical {
    /// Trajectory time \[s\] of the apex (the join of the pieces); equal to `pieces[1].start`.
    pub apex_time: f64,
    /// Piece 0 before the apex, piece 1 from the apex to touchdown.
    pub pieces: [Quintic; 2],
}

impl Vertical {
    /// From `from` at `start` through the apex height `apex` \[m\] (zero velocity) at
    /// `apex_time` to `to` at `end` (zero acceleration): two quintics (S1) joined at the
    /// apex with the acceleration (S4). Needs `start` < `apex_time` < `end`.
    pub fn through_apex(
        start: f64,
        from: State1,
        apex_time: f64,
        apex: f64,
        end: f64,
        to: State1,
    ) -> Vertical {
        let (t1, t2) = (apex_time - start, end - apex_time);
        let a = apex_acceleration(from, apex, t1, t2, to);
        let top = State1 { p: apex, v: 0.0, a };
        Vertical {
            apex_time,
            pieces: [
                Quintic::between(start, t1, from, top),
                Quintic::between(apex_time, t2, top, to),
            ],
        }
    }

    /// One quintic from `from` at `start` to `to` at `end` (a re-target after the apex).
    pub fn direct(start: f64, from: State1, end: f64, to: State1) -> Vertical {
        let q = Quintic::between(start, end - start, from, to);
        Vertical {
            apex_time: start,
            pieces: [q, q],
        }
    }

    /// Height, vertical velocity and acceleration at trajectory time `t` \[s\].
    #[inline]
    pub fn eval(&self, t: f64) -> State1 {
        if t < self.apex_time {
            self.pieces[0].eval(t)
        } else {
            self.pieces[1].eval(t)
        }
    }

    /// The same profile with its times moved by `shift` \[s\].
    pub fn shifted(self, shift: f64) -> Vertical {
        Vertical {
            apex_time: self.apex_time + shift,
            pieces: self.pieces.map(|p| p.shifted(shift)),
        }
    }
}

/// Peak speed of a rest-to-rest quintic (S1) over `distance` \[m\] (or \[rad\]) in `duration` \[s\]:
/// 15/8 · D/T, at mid-time (S2).
pub fn rest_to_rest_peak_speed(distance: f64, duration: f64) -> f64 {
    15.0 / 8.0 * distance.abs() / duration
}

/// Peak acceleration of a rest-to-rest quintic (S1): 10/√3 · D/T², at τ/T = 1/2 ∓ √3/6 (S2).
pub fn rest_to_rest_peak_acceleration(distance: f64, duration: f64) -> f64 {
    10.0 / 3f64.sqrt() * distance.abs() / (duration * duration)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quintic_meets_its_six_boundary_values() {
        let from = State1 {
            p: 0.3,
            v: -1.2,
            a: 4.0,
        };
        let to = State1 {
            p: -0.7,
            v: 0.5,
            a: -2.5,
        };
        let q = Quintic::between(2.0, 0.4, from, to);
        let (a, b) = (q.eval(2.0), q.eval(2.4));
        for (got, want) in [
            (a.p, from.p),
            (a.v, from.v),
            (a.a, from.a),
            (b.p, to.p),
            (b.v, to.v),
            (b.a, to.a),
        ] {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
    }

    #[test]
    fn the_rest_to_rest_quintic_is_the_general_one_from_rest() {
        let general = Quintic::between(0.5, 0.6, State1::rest(0.1), State1::rest(-0.35));
        let fast = Quintic::rest_to_rest(0.5, 0.6, 0.1, -0.35);
        for (a, b) in general.c.iter().zip(fast.c) {
            assert!((a - b).abs() < 1e-12 * a.abs().max(1.0), "{a} vs {b}");
        }
    }

    #[test]
    fn the_apex_acceleration_makes_the_jerk_continuous() {
        let from = State1 {
            p: 0.02,
            v: 0.1,
            a: -0.5,
        };
        let to = State1 {
            p: 0.15,
            v: -0.3,
            a: 0.0,
        };
        let v = Vertical::through_apex(1.0, from, 1.3, 0.2, 1.5, to);
        let (j0, j1) = (v.pieces[0].jerk(1.3), v.pieces[1].jerk(1.3));
        assert!((j0 - j1).abs() < 1e-9 * j0.abs().max(1.0), "{j0} vs {j1}");
        let top = v.eval(1.3);
        assert!((top.p - 0.2).abs() < 1e-15 && top.v.abs() < 1e-12);
        assert!((v.pieces[0].eval(1.3).a - top.a).abs() < 1e-9);
    }
}
