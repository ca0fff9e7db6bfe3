//! The servo bus as the session's shell: the rig's clock, one transaction per cycle (SYNC_WRITE of
//! goal position and speed, SYNC_READ of the feedback block), arming, and the caller's hooks for
//! requests (signals), observation (log, progress, live view) and a person placing a load.

use std::time::Instant;

use cdpr_core::cycle::Reading;
use cdpr_core::nalgebra::SVector;
use cdpr_core::session::station::LoadShell;
use cdpr_core::session::{Failure, Interrupt, Observed, Shell};
use cdpr_servo::transaction::Transaction;
use cdpr_servo::{BusError, Feedback, Goal, ServoId};

use crate::record::Truth;
use crate::rig::Rig;

/// The cycle's reading of one servo's feedback block.
pub fn reading(f: &Feedback) -> Reading {
    Reading { position: f.position, speed: f.speed, load: f.load, status: f.status.bits(), goal: f.goal_position }
}

/// Reads every servo's feedback block (nothing is written).
pub fn read<const M: usize>(rig: &mut Rig, ids: &[ServoId; M]) -> Result<[Feedback; M], BusError> {
    rig.bus.sync_read_feedback(ids)
}

/// Arms the servos: holds each at `hold` (its present position, `cdpr_core::session::arm`), then
/// torque on; nothing moves until the first cycle's goals.
pub fn arm<const M: usize>(rig: &mut Rig, ids: &[ServoId; M], hold: &[i32; M]) -> Result<(), BusError> {
    let goals: [(ServoId, Goal); M] = core::array::from_fn(|i| (ids[i], Goal { position: hold[i], ..Goal::default() }));
    rig.bus.sync_write_goals(&goals)?;
    for &id in ids {
        rig.bus.set_torque(id, true)?;
    }
    Ok(())
}

/// One cycle as the bus saw it: the session's view, every servo's full feedback, and the plant's truth
/// when the bus is the in-process simulation.
pub struct BusCycle<'a, const N: usize, const M: usize> {
    /// The session's cycle.
    pub observed: &'a Observed<'a, N, M>,
    /// The servos' feedback blocks.
    pub feedback: &'a [Feedback; M],
    /// The simulated plant's truth (`--mock` only; never seen by the controller).
    pub truth: Option<Truth<N, M>>,
}

/// A person placing or removing a load: called with `Some(w)` when asked to (false: wait for them),
/// with `None` while waiting (true: done).
pub type Prompt<'a, const N: usize> = dyn FnMut(Option<&SVector<f64, N>>) -> bool + 'a;

/// What the caller plugs into a [`BusShell`].
pub struct Hooks<'a, const N: usize, const M: usize> {
    /// A stop asked for from outside since the last cycle (Ctrl-C, SIGTERM).
    pub request: &'a mut dyn FnMut() -> Option<Interrupt>,
    /// Each cycle, after its transaction.
    pub observe: &'a mut dyn FnMut(&BusCycle<'_, N, M>),
    /// A person places or removes a load (`Some(w)`: asked to; `None`: polled, true when done).
    pub prompt: Option<&'a mut Prompt<'a, N>>,
}

/// The servo bus of a [`Rig`] as a session's shell. Servo `ids[i]` drives cable `i`.
pub struct BusShell<'a, const N: usize, const M: usize> {
    rig: &'a mut Rig,
    ids: [ServoId; M],
    /// The cycle's transaction (the state machine the firmware runs too).
    transaction: Transaction<M, 128>,
    feedback: [Feedback; M],
    hooks: Hooks<'a, N, M>,
    wall0: Instant,
    cycles_per_second: u64,
    k: u64,
    /// The last bus error, for messages.
    pub last_error: Option<BusError>,
}

impl<'a, const N: usize, const M: usize> BusShell<'a, N, M> {
    /// The shell of `rig`'s servos `ids` at a control period of `period` s.
    pub fn new(rig: &'a mut Rig, ids: [ServoId; M], period: f64, hooks: Hooks<'a, N, M>) -> Self {
        let baud = rig.baud;
        BusShell {
            rig,
            ids,
            transaction: Transaction::new(ids, baud, 0),
            feedback: [Feedback::default(); M],
            hooks,
            wall0: Instant::now(),
            cycles_per_second: (1.0 / period).ceil().max(1.0) as u64,
            k: 0,
            last_error: None,
        }
    }

    /// The rig.
    pub fn rig(&mut self) -> &mut Rig {
        self.rig
    }

    /// The servo IDs.
    pub fn ids(&self) -> &[ServoId; M] {
        &self.ids
    }

    /// The servos' last feedback.
    pub fn feedback(&self) -> &[Feedback; M] {
        &self.feedback
    }

    /// The cable of servo `id`.
    fn cable_of(&self, id: ServoId) -> usize {
        self.ids.iter().position(|i| *i == id).unwrap_or(0)
    }

    fn failure(&mut self, e: BusError) -> Failure {
        let f = Failure { cable: self.cable_of(e.servo), gone: e.is_closed() };
        self.last_error = Some(e);
        f
    }

    /// Torque off on every servo (a second Ctrl-C); errors are ignored, as the port may be gone.
    pub fn release(&mut self) {
        for id in self.ids {
            let _ = self.rig.bus.set_torque(id, false);
        }
    }

    /// The plant's truth, on a simulated bus.
    pub fn truth(&self) -> Option<Truth<N, M>> {
        let p = self.rig.probe.as_ref()?;
        let pose = p.true_pose()?;
        let t = p.tensions()?;
        // The probe's plant has the robot's type (the rig builds it on the same robot).
        (t.len() == M && pose.len() == N)
            .then(|| Truth { pose: SVector::from_column_slice(&pose), tensions: SVector::from_column_slice(&t) })
    }
}

impl<const N: usize, const M: usize> Shell<N, M> for BusShell<'_, N, M> {
    fn wait_until(&mut self, t: f64) -> f64 {
        self.rig.clock.sleep_until(t);
        self.rig.clock.now()
    }

    fn transact(&mut self, goals: Option<(&[i32; M], &[i32; M])>) -> Result<[Reading; M], Failure> {
        match self.rig.bus.control_cycle(&mut self.transaction, goals) {
            Ok(fb) => {
                self.feedback = fb;
                Ok(fb.map(|f| reading(&f)))
            }
            Err(e) => Err(self.failure(e)),
        }
    }

    fn arm(&mut self, hold: &[i32; M]) -> Result<(), Failure> {
        arm(self.rig, &self.ids, hold).map_err(|e| self.failure(e))
    }

    fn request(&mut self) -> Option<Interrupt> {
        (self.hooks.request)()
    }

    fn stopwatch(&self) -> f64 {
        self.wall0.elapsed().as_secs_f64()
    }

    fn observe(&mut self, c: &Observed<'_, N, M>) {
        // A late SYNC_READ reply makes the bus read that servo with READ from then on (ref §2); every
        // second, try SYNC_READ again, so one hiccup does not cost a round trip per servo for good.
        if self.k % self.cycles_per_second == 0 && self.ids.iter().any(|&id| self.rig.bus.uses_read_fallback(id)) {
            self.rig.bus.reset_read_fallback();
        }
        self.k += 1;
        let truth = self.truth();
        (self.hooks.observe)(&BusCycle { observed: c, feedback: &self.feedback, truth });
    }
}

impl<const N: usize, const M: usize> LoadShell<N, M> for BusShell<'_, N, M> {
    fn place_load(&mut self, w: &SVector<f64, N>) -> bool {
        if let Some(p) = &self.rig.probe {
            // The simulated user hangs the weight at once.
            p.hang(w.as_slice());
            return true;
        }
        match self.hooks.prompt.as_mut() {
            Some(ask) => ask(Some(w)),
            None => true,
        }
    }

    fn load_placed(&mut self) -> bool {
        match self.hooks.prompt.as_mut() {
            Some(ask) => ask(None),
            None => true,
        }
    }
}
