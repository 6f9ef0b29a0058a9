//! Filling a batch's lanes: a batch with every lane idle ([`Batch::new`]), a run's constants
//! and initial state taken into a lane ([`Batch::load`]), and a lane idled ([`Batch::park`]).

use super::*;

impl<'a> Batch<'a> {
    /// A batch for `runs` with every lane idle, its constants those of the first run (so that
    /// an idle lane, at rest at the origin, stays exactly there); `None` for no runs.
    pub(super) fn new(runs: &[(&'a ClosedLoop, &SimConfig)]) -> Option<Self> {
        let template = runs.first()?.0;
        let shared = template.kernel.m;
        let zero = Pack::default();
        let mut b = Batch {
            slot: [None; PACK],
            loops: [None; PACK],
            // (Every lane's matrices are the template's below.)
            m: Matrices::default(),
            alike: runs.iter().all(|(cl, _)| cl.kernel.m.same_bits(&shared)),
            shared,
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
        Some(b)
    }

    /// Copies the constants of `cl` into lane `l`.
    pub(super) fn set_constants(&mut self, l: usize, cl: &ClosedLoop) {
        let kn = &cl.kernel;
        for (d, s) in self.m.entries_mut().zip(kn.m.entries()) {
            d[l] = *s;
        }
        self.twip_zeros.set(
            l,
            has_twip_observer_zeros(&kn.m.n) && has_twip_estimator_zeros(&kn.m.estimator),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::design::{Design, DesignSpec};
    use crate::control::ismc::IsmcTuning;
    use crate::plant::disturbance::Disturbance;
    use crate::plant::variation::{PlantSchedule, Variation};
    use crate::sim::closed_loop::ObserverInput;

    /// The default design's ISMC loop with the switching gain `mu`, its plant's body mass
    /// scaled by `m_b` (the design stays nominal, as in a Monte-Carlo sample).
    fn sample(mu: f64, m_b: f64) -> ClosedLoop {
        let spec = DesignSpec {
            tuning: IsmcTuning {
                mu,
                ..IsmcTuning::default()
            },
            ..DesignSpec::default()
        };
        let d = Design::new(spec).expect("design");
        let mut v = Variation::none();
        v.factors[1] = m_b;
        let plant = PlantSchedule::new(d.spec.params, d.spec.b4_sign, v).expect("plant");
        ClosedLoop::new(
            plant,
            d.observer,
            d.ismc,
            Disturbance::none(),
            ObserverInput::Applied,
        )
    }

    fn alike(loops: &[ClosedLoop]) -> bool {
        let config = SimConfig::new(1e-3, 1.0, State::zeros()).expect("config");
        let runs: Vec<_> = loops.iter().map(|cl| (cl, &config)).collect();
        Batch::new(&runs).expect("runs").alike
    }

    #[test]
    fn runs_share_the_matrices_only_when_every_entry_has_the_same_bits() {
        let one_design: Vec<ClosedLoop> = [1.0, 0.8, 1.3].map(|m| sample(2.0, m)).into();
        assert!(
            alike(&one_design),
            "a Monte-Carlo set: one design, three plants"
        );
        assert!(alike(&one_design[..1]));
        let mut two_designs = one_design.clone();
        two_designs.push(sample(2.5, 1.0));
        assert!(
            !alike(&two_designs),
            "another switching gain: (G·B)⁻¹·μ differs"
        );
        // An entry of N that is 0 in one loop and −0 in another: equal as numbers, but a
        // product by it can differ in the sign of a zero, so they do not share.
        let mut signed = one_design.clone();
        let zero = &mut signed[2].kernel.m.n[0][3];
        assert_eq!(
            zero.to_bits(),
            0,
            "the entry is +0 in the TWIP's observer row"
        );
        *zero = -0.0;
        assert!(signed[2].kernel.m == one_design[0].kernel.m);
        assert!(!alike(&signed));
        assert!(Batch::new(&[]).is_none());
    }
}
