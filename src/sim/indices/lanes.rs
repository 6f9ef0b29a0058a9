//! [`IndexAccumulator`] for [`PACK`] runs at once, for the lane engine (`sim::lanes`).

use crate::lti::pack::{Mask, PACK, Pack, unrolled};

use super::{
    ControlIndices, ErrorAcc, ErrorIndices, HighPass, IndexAccumulator, SETTLING_FRACTION,
};

/// `new` where `on` is set, `old` elsewhere; `new` everywhere when `ALL` (the caller knows
/// every lane is set).
#[inline(always)]
fn keep<const ALL: bool>(on: Mask, new: Pack, old: Pack) -> Pack {
    if ALL { new } else { on.select(new, old) }
}

/// `m.select(new, old)` for a field about to take the result, `old` its value: blended in
/// registers and stored whole. (Seen as a select of the field's own value, it becomes a masked
/// store, which AMD's cores execute slowly; `black_box` keeps the compiler from seeing it.)
#[inline(always)]
fn merge(m: Mask, new: Pack, old: Pack) -> Pack {
    m.select(new, std::hint::black_box(old))
}

/// [`IndexAccumulator`] for [`PACK`] runs at once, lane by lane (for the lane engine
/// `sim::lanes`). Each lane performs the operations of the scalar accumulator in the same
/// order, so [`LaneIndices::lane`] gives the scalar accumulator's bits; the one rare branch
/// (building the high-pass filter) is taken lane by lane. `P` channels: three, as both
/// accumulators of a run have, for the lane engine's runs in lanes; one for a single run's
/// six error channels in lanes (`sim::run::Tally`).
#[derive(Debug, Clone)]
pub(crate) struct LaneIndices<const P: usize = 3> {
    itse: [Pack; P],
    itae: [Pack; P],
    ise: [Pack; P],
    iae: [Pack; P],
    peak: [Pack; P],
    /// The last sample above the band (t, |e|), if any.
    last: [Mask; P],
    last_t: [Pack; P],
    last_a: [Pack; P],
    /// The first sample back in the band after it, if any.
    after: [Mask; P],
    after_t: [Pack; P],
    after_a: [Pack; P],
    /// Whether a sample has been taken (the scalar `prev.is_some()`), and that sample.
    pushed: Mask,
    t_first: Pack,
    prev_t: Pack,
    prev_e: [Pack; P],
    /// t·e², t·|e|, e² and |e| of the previous sample, the left ends of the trapezoids (the
    /// scalar accumulator computes them again from (t0, e0): the same products, the same bits).
    prev_te2: [Pack; P],
    prev_ta: [Pack; P],
    prev_e2: [Pack; P],
    prev_a: [Pack; P],
    prev_u: [Pack; 2],
    peak_torque: Pack,
    effort: Pack,
    variation: Pack,
    hf_power: Pack,
    /// The high-pass filter of each lane, once built: coefficients, states, last outputs.
    hp_ready: Mask,
    hp_b: [Pack; 3],
    hp_a: [Pack; 2],
    hp_state: [[Pack; 4]; 2],
    hp_last: [Pack; 2],
}

impl<const P: usize> Default for LaneIndices<P> {
    fn default() -> Self {
        let (zero, no) = ([Pack::default(); P], [Mask::default(); P]);
        LaneIndices {
            itse: zero,
            itae: zero,
            ise: zero,
            iae: zero,
            peak: zero,
            last: no,
            last_t: zero,
            last_a: zero,
            after: no,
            after_t: zero,
            after_a: zero,
            pushed: Mask::default(),
            t_first: Pack::default(),
            prev_t: Pack::default(),
            prev_e: zero,
            prev_te2: zero,
            prev_ta: zero,
            prev_e2: zero,
            prev_a: zero,
            prev_u: [Pack::default(); 2],
            peak_torque: Pack::default(),
            effort: Pack::default(),
            variation: Pack::default(),
            hf_power: Pack::default(),
            hp_ready: Mask::default(),
            hp_b: [Pack::default(); 3],
            hp_a: [Pack::default(); 2],
            hp_state: [[Pack::default(); 4]; 2],
            hp_last: [Pack::default(); 2],
        }
    }
}

impl<const P: usize> LaneIndices<P> {
    /// Which lanes have taken a sample.
    #[inline(always)]
    pub(crate) fn pushed(&self) -> Mask {
        self.pushed
    }

    /// Starts lane `l` afresh, as a new scalar accumulator.
    pub(crate) fn reset(&mut self, l: usize) {
        let packs = [
            &mut self.itse,
            &mut self.itae,
            &mut self.ise,
            &mut self.iae,
            &mut self.peak,
            &mut self.last_t,
            &mut self.last_a,
            &mut self.after_t,
            &mut self.after_a,
            &mut self.prev_e,
            &mut self.prev_te2,
            &mut self.prev_ta,
            &mut self.prev_e2,
            &mut self.prev_a,
        ];
        for field in packs {
            for v in field.iter_mut() {
                v[l] = 0.0;
            }
        }
        for m in self.last.iter_mut().chain(self.after.iter_mut()) {
            m.set(l, false);
        }
        let singles = [
            &mut self.t_first,
            &mut self.prev_t,
            &mut self.peak_torque,
            &mut self.effort,
            &mut self.variation,
            &mut self.hf_power,
        ];
        for v in singles {
            v[l] = 0.0;
        }
        let small = self
            .prev_u
            .iter_mut()
            .chain(&mut self.hp_b)
            .chain(&mut self.hp_a);
        for v in small
            .chain(&mut self.hp_last)
            .chain(self.hp_state.iter_mut().flatten())
        {
            v[l] = 0.0;
        }
        self.pushed.set(l, false);
        self.hp_ready.set(l, false);
    }

    /// [`IndexAccumulator::push`] in every lane: errors `e`, and the control `u` when given
    /// (without, the control part is left as it is, as for an accumulator of estimation errors
    /// whose control indices are not read).
    #[inline(always)]
    pub(crate) fn push(&mut self, t: Pack, e: &[Pack; P], u: Option<&[Pack; 2]>) {
        let on = self.pushed;
        let h = t - self.prev_t;
        // After a run's first sample every lane has a previous one, and the selects that
        // keep a lane's sums until then are left out.
        if on.all() {
            for (i, ei) in e.iter().enumerate() {
                self.push_channel::<true>(i, t, *ei, on);
            }
        } else {
            for (i, ei) in e.iter().enumerate() {
                self.push_channel::<false>(i, t, *ei, on);
            }
        }
        if let Some(u) = u {
            if (on & self.hp_ready).all() {
                self.push_control::<true>(t, h, u);
            } else {
                self.push_control::<false>(t, h, u);
            }
        }
        self.t_first = on.select(self.t_first, t);
        self.prev_t = t;
        self.pushed = Mask::splat(true);
        self.prev_e = *e;
    }

    /// `ErrorAcc::push` of channel i in every lane.
    #[inline(always)]
    fn push_channel<const ALL: bool>(&mut self, i: usize, t: Pack, ei: Pack, on: Mask) {
        let h = t - self.prev_t;
        let a = ei.abs();
        let (te2, ta, e2) = (t * ei * ei, t * a, ei * ei);
        let itse = self.itse[i] + 0.5 * h * (self.prev_te2[i] + te2);
        let itae = self.itae[i] + 0.5 * h * (self.prev_ta[i] + ta);
        let ise = self.ise[i] + 0.5 * h * (self.prev_e2[i] + e2);
        let iae = self.iae[i] + 0.5 * h * (self.prev_a[i] + a);
        (
            self.prev_te2[i],
            self.prev_ta[i],
            self.prev_e2[i],
            self.prev_a[i],
        ) = (te2, ta, e2, a);
        self.itse[i] = keep::<ALL>(on, itse, self.itse[i]);
        self.itae[i] = keep::<ALL>(on, itae, self.itae[i]);
        self.ise[i] = keep::<ALL>(on, ise, self.ise[i]);
        self.iae[i] = keep::<ALL>(on, iae, self.iae[i]);
        // `f64::max` for the finite, non-negative values a run's samples have.
        let peak = merge(a.gt(self.peak[i]), a, self.peak[i]);
        self.peak[i] = peak;
        let over = a.gt(SETTLING_FRACTION * peak);
        let back = !over & self.last[i] & !self.after[i];
        self.last[i] = self.last[i] | over;
        self.last_t[i] = merge(over, t, self.last_t[i]);
        self.last_a[i] = merge(over, a, self.last_a[i]);
        self.after[i] = !over & (self.after[i] | back);
        self.after_t[i] = merge(back, t, self.after_t[i]);
        self.after_a[i] = merge(back, a, self.after_a[i]);
    }

    /// The control part of [`IndexAccumulator::push`], before the previous sample moves on.
    #[inline(always)]
    fn push_control<const ALL: bool>(&mut self, t: Pack, h: Pack, u: &[Pack; 2]) {
        let sq = |a: Pack, b: Pack| a * a + b * b;
        let [u0, u1] = *u;
        let [p0, p1] = self.prev_u;
        let on = self.pushed;
        self.peak_torque = self.peak_torque.max(u0.abs()).max(u1.abs());
        let effort = self.effort + 0.5 * h * (sq(p0, p1) + sq(u0, u1));
        let variation = self.variation + ((u0 - p0).abs() + (u1 - p1).abs());
        self.effort = keep::<ALL>(on, effort, self.effort);
        self.variation = keep::<ALL>(on, variation, self.variation);
        // The filter is built at the first pair of samples whose step it can represent.
        if !ALL && (on & !self.hp_ready).any() {
            self.build_filters(t);
        }
        let on = on & self.hp_ready;
        let (b, a) = (self.hp_b, self.hp_a);
        let mut y = [Pack::default(); 2];
        unrolled!(wheel in [0, 1] {
            let [x1, x2, y1, y2] = self.hp_state[wheel];
            let x = u[wheel];
            y[wheel] = b[0] * x + b[1] * x1 + b[2] * x2 - a[0] * y1 - a[1] * y2;
            let next = [x, x1, y[wheel], y1];
            unrolled!(j in [0, 1, 2, 3] {
                self.hp_state[wheel][j] = keep::<ALL>(on, next[j], self.hp_state[wheel][j]);
            });
        });
        let [l0, l1] = self.hp_last;
        let hf = self.hf_power + 0.5 * h * (sq(l0, l1) + sq(y[0], y[1]));
        self.hf_power = keep::<ALL>(on, hf, self.hf_power);
        unrolled!(wheel in [0, 1] {
            self.hp_last[wheel] = keep::<ALL>(on, y[wheel], self.hp_last[wheel]);
        });
        self.prev_u = *u;
    }

    /// Builds the high-pass filter of each lane that has a previous sample and none yet.
    #[cold]
    #[inline(never)]
    fn build_filters(&mut self, t: Pack) {
        for l in 0..PACK {
            if !self.pushed.get(l) || self.hp_ready.get(l) {
                continue;
            }
            let u0 = [self.prev_u[0][l], self.prev_u[1][l]];
            if let Some(f) = HighPass::new(t[l] - self.prev_t[l], &u0) {
                self.hp_ready.set(l, true);
                for (dst, v) in self.hp_b.iter_mut().zip(f.b) {
                    dst[l] = v;
                }
                for (dst, v) in self.hp_a.iter_mut().zip(f.a) {
                    dst[l] = v;
                }
                for last in &mut self.hp_last {
                    last[l] = 0.0;
                }
                for (wheel, state) in self.hp_state.iter_mut().enumerate() {
                    for (dst, v) in state.iter_mut().zip(f.state[wheel]) {
                        dst[l] = v;
                    }
                }
            }
        }
    }

    /// Lane `l` as the scalar accumulator that took the same samples.
    pub(crate) fn lane(&self, l: usize) -> IndexAccumulator<P> {
        let errors = std::array::from_fn(|i| ErrorAcc {
            idx: ErrorIndices {
                itse: self.itse[i][l],
                itae: self.itae[i][l],
                ise: self.ise[i][l],
                iae: self.iae[i][l],
                settling_time: None,
                peak: self.peak[i][l],
            },
            last_exceed: self.last[i]
                .get(l)
                .then_some((self.last_t[i][l], self.last_a[i][l])),
            after_exceed: self.after[i]
                .get(l)
                .then_some((self.after_t[i][l], self.after_a[i][l])),
        });
        let pushed = self.pushed.get(l);
        let hp = self.hp_ready.get(l).then(|| {
            (
                HighPass {
                    b: self.hp_b.map(|v| v[l]),
                    a: self.hp_a.map(|v| v[l]),
                    state: self.hp_state.map(|s| s.map(|v| v[l])),
                },
                self.hp_last.map(|v| v[l]),
            )
        });
        IndexAccumulator {
            errors,
            prev: pushed.then(|| {
                (
                    self.prev_t[l],
                    self.prev_e.map(|v| v[l]),
                    self.prev_u.map(|v| v[l]),
                )
            }),
            control: ControlIndices {
                peak_torque: self.peak_torque[l],
                effort: self.effort[l],
                chattering: self.variation[l],
                hf_share: None,
            },
            t_first: pushed.then_some(self.t_first[l]),
            hp,
            hf_power: self.hf_power[l],
        }
    }
}
