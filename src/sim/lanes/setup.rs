//! Filling a batch's lanes: a batch with every lane idle ([`Batch::new`]), a run's constants
//! and initial state taken into a lane ([`Batch::load`]), and a lane idled ([`Batch::park`]).

use super::*;

impl<'a> Batch<'a> {
    /// A batch with every lane idle, its constants those of `template` (so that an idle lane,
    /// at rest at the origin, stays exactly there).
    pub(super) fn new(template: &'a ClosedLoop) -> Self {
        let zero = Pack::default();
        let mut b = Batch {
            slot: [None; PACK],
            loops: [None; PACK],
            n: [[zero; ROWS]; 6],
            n_dy: [[zero; 2]; 3],
            n_u: [[zero; 6]; 2],
            gamma_mu: [[zero; 2]; 2],
            gamma_k: [[zero; 2]; 2],
            estimator: [[zero; 6]; 6],
            twip_zeros: Mask::default(),
            delta: Pack::splat(1.0),
            sign: Mask::default(),
            scalar_phi: Mask::default(),
            switching: [Switching::BoundaryLayer; PACK],
            sliding: Mask::default(),
            applied: Mask::default(),
            p: [zero; 19],
            b4: zero,
            ramp: Pack::splat(f64::NEG_INFINITY),
            disturbed: Mask::default(),
            dt: Pack::splat(1e-3),
            steps: Pack::splat(f64::INFINITY),
            k: Pack::default(),
            active: Mask::default(),
            w: [zero; STATES],
            d: [zero; 2],
            outputs: LaneIndices::default(),
            estimation: LaneIndices::default(),
            estimating: Mask::default(),
            band: zero,
            reached: Mask::default(),
            reached_at: zero,
            ended: [None; PACK],
            t_ended: [0.0; PACK],
            trig: TrigPacks::new(),
        };
        for l in 0..PACK {
            b.set_constants(l, template);
            b.park(l);
        }
        b
    }

    /// Copies the constants of `cl` into lane `l`.
    pub(super) fn set_constants(&mut self, l: usize, cl: &ClosedLoop) {
        let kn = &cl.kernel;
        fn columns<const R: usize, const C: usize>(
            dst: &mut [[Pack; R]; C],
            src: &[[f64; R]; C],
            l: usize,
        ) {
            for (d, s) in dst.iter_mut().flatten().zip(src.iter().flatten()) {
                d[l] = *s;
            }
        }
        columns(&mut self.n, &kn.n, l);
        columns(&mut self.n_dy, &kn.n_dy, l);
        columns(&mut self.n_u, &kn.n_u, l);
        columns(&mut self.gamma_mu, &kn.gamma_mu, l);
        columns(&mut self.gamma_k, &kn.gamma_k, l);
        columns(&mut self.estimator, &kn.estimator, l);
        self.twip_zeros.set(
            l,
            has_twip_observer_zeros(&kn.n) && has_twip_estimator_zeros(&kn.estimator),
        );
        self.delta[l] = kn.delta;
        // The packs compute the boundary layer, and sign where `sign` is set; every other φ
        // goes lane by lane (a new variant must be placed here: the match is exhaustive).
        let (sign, scalar) = match kn.switching {
            Switching::BoundaryLayer => (false, false),
            Switching::Sign => (true, false),
            Switching::Tanh => (false, true),
        };
        self.sign.set(l, sign);
        self.scalar_phi.set(l, scalar);
        self.switching[l] = kn.switching;
        self.sliding.set(l, kn.sliding);
        self.applied.set(l, kn.applied);
        let plant = cl.plant().final_plant();
        for (d, v) in self.p.iter_mut().zip(plant.derived().p) {
            d[l] = v;
        }
        self.b4[l] = plant.b4_sign().factor();
        self.ramp[l] = cl.plant().variation().ramp.unwrap_or(f64::NEG_INFINITY);
        self.disturbed.set(l, !cl.disturbance.is_none());
    }

    /// Starts run `run` of loop `cl` in lane `l`.
    pub(super) fn load(&mut self, l: usize, run: usize, cl: &'a ClosedLoop, config: &SimConfig) {
        self.set_constants(l, cl);
        self.slot[l] = Some(run);
        self.loops[l] = Some(cl);
        self.dt[l] = config.dt;
        self.steps[l] = config.steps as f64;
        self.k[l] = 0.0;
        self.active.set(l, true);
        let w = cl.kernel.kernel_state(&cl.initial_state(&config.x0));
        for (s, v) in self.w.iter_mut().zip(w) {
            s[l] = v;
        }
        let d = cl.disturbance.at(0.0);
        self.d[0][l] = d[0];
        self.d[1][l] = d[1];
        self.outputs.reset(l);
        self.estimation.reset(l);
        self.estimating.set(l, config.estimation_indices);
        self.band[l] = 0.0;
        self.reached.set(l, false);
        self.reached_at[l] = 0.0;
    }

    /// Idles lane `l`: at rest at the origin, undisturbed, settled, never ending.
    pub(super) fn park(&mut self, l: usize) {
        self.slot[l] = None;
        self.loops[l] = None;
        for s in &mut self.w {
            s[l] = 0.0;
        }
        self.d[0][l] = 0.0;
        self.d[1][l] = 0.0;
        self.disturbed.set(l, false);
        self.ramp[l] = f64::NEG_INFINITY;
        self.scalar_phi.set(l, false);
        self.steps[l] = f64::INFINITY;
        self.active.set(l, false);
        self.estimating.set(l, false);
    }
}
