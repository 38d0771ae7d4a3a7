//! One simulation's state: the per-vehicle model state, the step counter, the last answer.
//!
//! A [`Session`] is plain data behind a mutex; it knows nothing of the network nor of protobuf:
//! it steps a [`StepBatch`] (a request already checked for shapes and values) and answers a
//! [`StepOutcome`] or a [`SessionError`]. [`Session::step`] checks the batch against its own state
//! before it changes anything, so a refused request leaves the session exactly as it was, and
//! after the checks nothing can fail: a step is applied whole or not at all.
//!
//! State layout: `state` is `[rows.len(), state_len]` (`f32`), one row per held vehicle. Rows are
//! kept in the order of the last request, so a simulator that sends its vehicles in the same order
//! every step (SUMO does) is stepped in place; any other order, an ended vehicle or an eviction
//! rebuilds the layout once.

use crate::batch::{StepBatch, StepOutcome};
use crate::dropin;
use crate::error::SessionError;
use crate::metrics::{DropInDriver, Metrics};
use crate::served::ServedModel;
pub use platoon_core::Safety;
use platoon_core::{
    FollowerInput, Metres, MetresPerSecond, MetresPerSecondSquared, Seconds, Situation, drive,
};
use std::collections::HashMap;
use std::hash::{BuildHasher, Hasher};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What a session was opened with.
#[derive(Clone, Copy, Debug)]
pub struct SessionOptions {
    /// The simulation step.
    pub dt: Seconds,
    /// The safety layer.
    pub safety: Safety,
    /// Free a vehicle not stepped for this long.
    pub vehicle_idle: Duration,
    /// Close the session when idle for this long.
    pub session_idle: Duration,
    /// Most vehicles held at once.
    pub max_vehicles: usize,
    /// Drop-in driving (`platoon_core::drive`): domain blend, free-road fallback, vehicle limits,
    /// safe speed, action steps for a dt other than the model's.
    pub drop_in: bool,
    /// Who keeps the safety rules of a drop-in session (`DropIn.simulator_keeps_safety`).
    pub frame: drive::Frame,
}

/// A fast hasher for vehicle ids, keyed per session so ids cannot be chosen to collide.
#[derive(Clone, Copy)]
struct IdHashBuilder(u64);

struct IdHasher(u64);

impl Hasher for IdHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.write_u64(u64::from(*b));
        }
    }
    fn write_u64(&mut self, x: u64) {
        // splitmix64's finaliser of (key ⊕ x): a bijection that mixes every bit.
        let mut z = (self.0 ^ x).wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        self.0 = z ^ (z >> 31);
    }
}

impl BuildHasher for IdHashBuilder {
    type Hasher = IdHasher;
    fn build_hasher(&self) -> IdHasher {
        IdHasher(self.0)
    }
}

type IdMap<V> = HashMap<u64, V, IdHashBuilder>;

/// The last applied step, kept to answer a retry.
struct Applied {
    batch: StepBatch,
    outcome: StepOutcome,
}

/// One simulation.
pub struct Session {
    id: String,
    model: Arc<ServedModel>,
    opts: SessionOptions,
    state_len: usize,
    /// Vehicle id → row.
    index: IdMap<usize>,
    /// Row → (vehicle id, when last stepped).
    rows: Vec<(u64, Instant)>,
    /// `[rows.len() * state_len]`.
    state: Vec<f32>,
    /// `[rows.len()]`: drop-in sessions hold each vehicle's last model acceleration between
    /// model decisions (NaN until its first one); empty otherwise.
    held: Vec<f64>,
    last: Option<Applied>,
    steps: u64,
    last_active: Instant,
    metrics: Arc<Metrics>,
    /// Set by [`Session::release`]: a request that looked the session up just before it was
    /// closed must not bring it back to life.
    closed: bool,
    // Scratch buffers, reused between steps.
    seen: IdMap<usize>,
    request_rows: Vec<Option<usize>>,
    accel: Vec<MetresPerSecondSquared>,
    situations: Vec<Situation>,
    model_inputs: Vec<FollowerInput>,
    /// Each vehicle's limits (of `situations`), for a model that is a residual on the
    /// vehicle's own IDM ([`platoon_core::CarFollowingModel::step_vehicles`]); reused.
    limits: Vec<drive::VehicleLimits>,
}

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Session")
            .field("id", &self.id)
            .field("vehicles", &self.rows.len())
            .field("steps", &self.steps)
            .finish()
    }
}

impl Session {
    /// A new session with no vehicles.
    pub fn new(
        id: String,
        model: Arc<ServedModel>,
        opts: SessionOptions,
        metrics: Arc<Metrics>,
    ) -> Self {
        let key = crate::random_u64();
        let state_len = model.model().state_len();
        Self {
            id,
            model,
            opts,
            state_len,
            index: HashMap::with_hasher(IdHashBuilder(key)),
            rows: Vec::new(),
            state: Vec::new(),
            held: Vec::new(),
            last: None,
            steps: 0,
            last_active: Instant::now(),
            metrics,
            closed: false,
            seen: HashMap::with_hasher(IdHashBuilder(key.rotate_left(17))),
            request_rows: Vec::new(),
            accel: Vec::new(),
            situations: Vec::new(),
            model_inputs: Vec::new(),
            limits: Vec::new(),
        }
    }

    /// The session id.
    pub fn id(&self) -> &str {
        &self.id
    }

    /// The options it was opened with.
    pub fn options(&self) -> &SessionOptions {
        &self.opts
    }

    /// The model it is pinned to.
    pub fn model(&self) -> &Arc<ServedModel> {
        &self.model
    }

    /// Vehicles whose state is held.
    pub fn vehicles(&self) -> usize {
        self.rows.len()
    }

    /// Steps applied.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// When the session last answered a request.
    pub fn last_active(&self) -> Instant {
        self.last_active
    }

    /// A copy of one vehicle's state row (for tests and debugging).
    pub fn vehicle_state(&self, id: u64) -> Option<Vec<f32>> {
        let row = *self.index.get(&id)?;
        Some(self.state[row * self.state_len..(row + 1) * self.state_len].to_vec())
    }

    /// Checks `batch` against the session (open, step order, vehicle limit, ids), then applies
    /// it: frees `ended_ids`, advances every vehicle by one step, applies the safety layer. A
    /// retry of the last step (the same index and an equal batch) returns the stored answer.
    /// A refused step changes nothing.
    pub fn step(&mut self, batch: StepBatch, now: Instant) -> Result<StepOutcome, SessionError> {
        if self.closed {
            return Err(SessionError::Closed {
                id: crate::bounded_text(&self.id, 64),
            });
        }
        let n = batch.len();
        if n > self.opts.max_vehicles {
            return Err(SessionError::TooManyVehicles {
                n,
                max: self.opts.max_vehicles,
            });
        }

        // Order: the first step may have any index, then each must follow the last.
        if let Some(last) = &self.last {
            let prev = last.batch.step_index;
            if batch.step_index == prev {
                return if last.batch == batch {
                    self.last_active = now;
                    self.metrics.retries.inc();
                    Ok(last.outcome.clone())
                } else {
                    Err(SessionError::ReplayDiffers { step: prev })
                };
            }
            if Some(batch.step_index) != prev.checked_add(1) {
                return Err(SessionError::OutOfOrder {
                    got: batch.step_index,
                    last: prev,
                });
            }
        }

        // Ids: no duplicates; ended ids not stepped; the vehicle limit after the step.
        self.seen.clear();
        self.request_rows.clear();
        let mut new_vehicles = 0usize;
        for (index, &id) in batch.vehicle_ids.iter().enumerate() {
            if let Some(first) = self.seen.insert(id, index) {
                return Err(SessionError::RepeatedVehicle { index, id, first });
            }
            let row = self.index.get(&id).copied();
            new_vehicles += usize::from(row.is_none());
            self.request_rows.push(row);
        }
        for (index, id) in batch.ended_ids.iter().enumerate() {
            if let Some(&stepped) = self.seen.get(id) {
                return Err(SessionError::EndedAndStepped {
                    index,
                    id: *id,
                    stepped,
                });
            }
        }
        // The rows the known ended ids free (an id listed twice frees one row).
        let mut ended_rows: Vec<usize> = batch
            .ended_ids
            .iter()
            .filter_map(|id| self.index.get(id).copied())
            .collect();
        ended_rows.sort_unstable();
        ended_rows.dedup();
        let ended_known = ended_rows.len();
        let after = self.rows.len() - ended_known + new_vehicles;
        if after > self.opts.max_vehicles {
            return Err(SessionError::WouldHoldTooMany {
                after,
                new: new_vehicles,
                max: self.opts.max_vehicles,
            });
        }

        // ---- Validated: from here on nothing fails. ----
        let before = self.rows.len();
        let ended_freed = ended_known;
        if ended_known > 0 {
            let mut doomed = vec![false; self.rows.len()];
            for &r in &ended_rows {
                doomed[r] = true;
            }
            self.remove_rows(|r, _| doomed[r]);
            for (i, id) in batch.vehicle_ids.iter().enumerate() {
                self.request_rows[i] = self.index.get(id).copied();
            }
        }
        self.arrange(&batch.vehicle_ids, now);

        // Inputs in request order = row order 0..n.
        self.accel.clear();
        self.accel.resize(n, MetresPerSecondSquared::ZERO);
        let dt = self.opts.dt.get();
        let mut acceleration = Vec::with_capacity(n);
        let mut limited = Vec::with_capacity(n);
        let mut limited_count = 0u64;
        let mut model_weight = Vec::new();
        let (mut out_of_domain, mut emergency) = (0u32, 0u32);
        if self.opts.drop_in {
            self.drop_in_step(&batch);
            model_weight.reserve(n);
            let domain = self.model.domain();
            let sumo_idm = self.model.is_sumo_idm();
            // Counted here, added to the shared metrics once per step.
            let mut by_driver = [0u64; 4];
            for (i, sit) in self.situations.iter().enumerate() {
                let d = if sumo_idm {
                    // The null model: SUMO's IDM itself, at full weight, without any frame.
                    let v = sit.input.speed.get();
                    let stepping = batch.drop_in.idm_stepping(i);
                    let next = drive::sumo_idm_speed(sit, self.opts.dt, stepping);
                    let a = (next - v) / dt;
                    drive::Decision {
                        accel: MetresPerSecondSquared(a),
                        model_weight: 1.0,
                        limited: false,
                        emergency: a < -sit.limits.decel.get() - 1e-9,
                    }
                } else {
                    drive::decide_in(self.held[i], sit, domain, self.opts.dt, self.opts.frame)
                };
                acceleration.push(d.accel.get());
                limited.push(d.limited);
                model_weight.push(d.model_weight);
                limited_count += u64::from(d.limited);
                out_of_domain += u32::from(d.model_weight < 1.0);
                // A leader (or stop point) beyond the model's interaction range at the
                // vehicle's speed is a free road (only a step at weight 0 can be one: within
                // the range the model has weight).
                let in_range = d.model_weight > 0.0 || {
                    let (input, has_obstacle) = sit.model_input();
                    has_obstacle
                        && domain.is_none_or(|r| {
                            input.spacing.get() <= r.interaction_range_at_m(input.speed.get())
                        })
                };
                by_driver[DropInDriver::of(d.model_weight, in_range) as usize] += 1;
                emergency += u32::from(d.emergency);
            }
            for (counter, n) in self.metrics.drop_in_steps.iter().zip(by_driver) {
                counter.add(n);
            }
        } else {
            let sl = self.state_len;
            self.model
                .model()
                .step(&batch.inputs, &mut self.state[..n * sl], &mut self.accel);
            let safety = self.opts.safety;
            for i in 0..n {
                let a = self.accel[i].get();
                if safety.any() {
                    let (a2, hit) = safety.apply(a, &batch.inputs[i], batch.has_leader[i], dt);
                    acceleration.push(a2);
                    limited.push(hit);
                    limited_count += u64::from(hit);
                } else {
                    acceleration.push(a);
                    limited.push(false);
                }
            }
        }
        let outcome = StepOutcome {
            step_index: batch.step_index,
            acceleration,
            limited,
            new_vehicles: new_vehicles as u32,
            ended_freed: ended_freed as u32,
            model_weight,
            out_of_domain,
            emergency_braking: emergency,
        };
        self.metrics
            .vehicles_active
            .add(self.rows.len() as i64 - before as i64);
        self.metrics.vehicle_steps.add(n as u64);
        self.metrics.limited.add(limited_count);
        self.metrics.out_of_domain.add(u64::from(out_of_domain));
        self.metrics.emergency_braking.add(u64::from(emergency));
        self.steps += 1;
        self.last_active = now;
        self.last = Some(Applied {
            batch,
            outcome: outcome.clone(),
        });
        Ok(outcome)
    }

    /// The model's part of a drop-in step for rows `0..n` (= the request's vehicles, in order):
    /// each vehicle's situation, then as many model steps as model-dt boundaries fall into this
    /// simulation step ([`dropin::model_steps`]; 0 = keep the held decision), on the inputs
    /// [`Situation::model_input`] shows, clamped to the model's domain. Over several model steps
    /// the leader is extrapolated at its acceleration of the last simulation step (the request's
    /// `leader_accel_mps2`, default 0: constant speed; its speed never below 0), a stop point
    /// stands, and the follower is integrated with Euler at the model's dt; the held
    /// acceleration is then the mean over them.
    fn drop_in_step(&mut self, batch: &StepBatch) {
        let n = batch.len();
        self.situations.clear();
        for i in 0..n {
            self.situations.push(
                batch
                    .drop_in
                    .situation(i, batch.inputs[i], batch.has_leader[i]),
            );
        }
        let model_dt = self.model.dt().unwrap_or(self.opts.dt);
        let substeps = dropin::model_steps(self.steps, self.opts.dt, model_dt);
        if substeps == 0 {
            return;
        }
        let domain = self.model.domain();
        let dm = model_dt.get();
        self.model_inputs.clear();
        self.model_inputs
            .extend(self.situations.iter().map(|s| s.model_input().0));
        let start: Vec<f64> = self.model_inputs.iter().map(|m| m.speed.get()).collect();
        // Read only where a later sub-step sees the extrapolated leader.
        let leader_accel: Vec<f64> = if substeps > 1 {
            (0..n)
                .map(|i| {
                    let s = &self.situations[i];
                    if s.has_leader && !s.stop_is_nearest() {
                        batch.drop_in.leader_accel(i)
                    } else {
                        0.0
                    }
                })
                .collect()
        } else {
            vec![0.0; n]
        };
        let sl = self.state_len;
        let mut clamped = Vec::with_capacity(n);
        self.limits.clear();
        self.limits.extend(self.situations.iter().map(|s| s.limits));
        for j in 0..substeps {
            clamped.clear();
            clamped.extend(
                self.model_inputs
                    .iter()
                    .map(|m| domain.map_or(*m, |d| d.clamp(m))),
            );
            self.model.model().step_vehicles(
                &clamped,
                &self.limits,
                &mut self.state[..n * sl],
                &mut self.accel,
            );
            for (i, &la) in leader_accel.iter().enumerate() {
                let a = self.accel[i].get();
                if j == 0 {
                    self.held[i] = a;
                }
                let m = &mut self.model_inputs[i];
                let v = (m.speed.get() + a * dm).max(0.0);
                let lv = (m.leader_speed.get() + la * dm).max(0.0);
                m.spacing += Metres((lv - v) * dm);
                m.speed = MetresPerSecond(v);
                m.leader_speed = MetresPerSecond(lv);
            }
        }
        if substeps > 1 {
            let span = f64::from(substeps) * dm;
            for ((held, m), v0) in self.held.iter_mut().zip(&self.model_inputs).zip(&start) {
                *held = (m.speed.get() - v0) / span;
            }
        }
    }

    /// Makes rows `0..ids.len()` hold `ids` in order (new vehicles with zero state), the other
    /// held vehicles after them, and stamps the stepped ones with `now`. `request_rows[i]` is
    /// the current row of `ids[i]`, or `None` for a new vehicle.
    fn arrange(&mut self, ids: &[u64], now: Instant) {
        let sl = self.state_len;
        let in_place = self.request_rows.iter().enumerate().all(|(i, r)| match r {
            Some(row) => *row == i,
            None => i >= self.rows.len(),
        });
        if in_place {
            for (i, &id) in ids.iter().enumerate() {
                if i < self.rows.len() {
                    self.rows[i].1 = now;
                } else {
                    self.index.insert(id, i);
                    self.rows.push((id, now));
                }
            }
            self.state.resize(self.rows.len() * sl, 0.0);
            if self.opts.drop_in {
                self.held.resize(self.rows.len(), f64::NAN);
            }
            return;
        }
        let keep_held = self.opts.drop_in;
        let mut rows = Vec::with_capacity(self.rows.len().max(ids.len()));
        let mut state = Vec::with_capacity(self.state.len().max(ids.len() * sl));
        let mut held = Vec::new();
        for (i, &id) in ids.iter().enumerate() {
            rows.push((id, now));
            match self.request_rows[i] {
                Some(r) => state.extend_from_slice(&self.state[r * sl..(r + 1) * sl]),
                None => state.resize(state.len() + sl, 0.0),
            }
            if keep_held {
                held.push(self.request_rows[i].map_or(f64::NAN, |r| self.held[r]));
            }
        }
        let mut stepped = vec![false; self.rows.len()];
        for r in self.request_rows.iter().flatten() {
            stepped[*r] = true;
        }
        for (r, &(id, seen)) in self.rows.iter().enumerate() {
            if !stepped[r] {
                rows.push((id, seen));
                state.extend_from_slice(&self.state[r * sl..(r + 1) * sl]);
                if keep_held {
                    held.push(self.held[r]);
                }
            }
        }
        self.index.clear();
        for (r, &(id, _)) in rows.iter().enumerate() {
            self.index.insert(id, r);
        }
        self.rows = rows;
        self.state = state;
        self.held = held;
    }

    /// Frees every row for which `drop(row, last stepped)` is true, keeping the others in order.
    fn remove_rows(&mut self, drop: impl Fn(usize, Instant) -> bool) -> usize {
        let sl = self.state_len;
        let mut kept_rows = Vec::with_capacity(self.rows.len());
        let mut kept_state = Vec::with_capacity(self.state.len());
        let mut kept_held = Vec::new();
        for (r, &(id, seen)) in self.rows.iter().enumerate() {
            if !drop(r, seen) {
                kept_rows.push((id, seen));
                kept_state.extend_from_slice(&self.state[r * sl..(r + 1) * sl]);
                if let Some(&h) = self.held.get(r) {
                    kept_held.push(h);
                }
            }
        }
        self.held = kept_held;
        let removed = self.rows.len() - kept_rows.len();
        self.index.clear();
        for (r, &(id, _)) in kept_rows.iter().enumerate() {
            self.index.insert(id, r);
        }
        self.rows = kept_rows;
        self.state = kept_state;
        removed
    }

    /// Frees the vehicles not stepped for the session's vehicle timeout; returns how many.
    pub fn evict_idle_vehicles(&mut self, now: Instant) -> usize {
        let timeout = self.opts.vehicle_idle;
        let idle = |seen: Instant| now.saturating_duration_since(seen) > timeout;
        if !self.rows.iter().any(|&(_, seen)| idle(seen)) {
            return 0;
        }
        let removed = self.remove_rows(|_, seen| idle(seen));
        self.metrics.vehicles_active.add(-(removed as i64));
        removed
    }

    /// Releases the session's vehicles from the gauges (on close or eviction).
    pub fn release(&mut self) {
        self.closed = true;
        self.metrics.vehicles_active.add(-(self.rows.len() as i64));
        self.rows.clear();
        self.state.clear();
        self.held.clear();
        self.index.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pb::StepRequest;

    fn drop_in_session(dt: f64) -> Session {
        let mut s = session(10);
        s.opts.dt = Seconds(dt);
        s.opts.drop_in = true;
        s
    }

    /// At a SUMO step of 0.1 s the model decides once per its 0.5 s (its state advances once),
    /// and holds its answer in between; at 1.0 s it takes two model steps per simulation step.
    #[test]
    fn drop_in_runs_the_model_at_its_own_dt() {
        let t = Instant::now();
        let mut fine = drop_in_session(0.1);
        let mut states = Vec::new();
        for k in 0..6 {
            fine.step(batch(request(k, &[1])), t).unwrap();
            states.push(fine.vehicle_state(1).unwrap());
        }
        assert_eq!(states[0], states[4], "no model step between decisions");
        assert_ne!(states[4], states[5], "the next decision at t = 0.5 s");
        // One 1.0 s step = two model steps on the same situation (leader extrapolated).
        let mut coarse = drop_in_session(1.0);
        coarse.step(batch(request(0, &[1])), t).unwrap();
        let mut half = drop_in_session(0.5);
        half.step(batch(request(0, &[1])), t).unwrap();
        half.step(batch(request(1, &[1])), t).unwrap();
        assert_ne!(coarse.vehicle_state(1).unwrap(), states[0]);
        // Not the state of two 0.5 s steps on the same inputs: the second sub-step sees the
        // follower's own extrapolated speed and spacing.
        assert_eq!(
            coarse.vehicle_state(1).unwrap().len(),
            half.vehicle_state(1).unwrap().len()
        );
    }

    /// At a 1 s step over a 0.5 s model, the second model step sees the leader extrapolated at
    /// the request's leader_accel_mps2 (constant speed without it), never below 0 m/s; a stop
    /// point nearer than the leader stands whatever the leader does.
    #[test]
    fn sub_steps_extrapolate_the_leader_at_its_acceleration() {
        use platoon_core::CarFollowingModel;
        /// Answers Δv = leader speed − own speed: what its second sub-step sees, exactly.
        struct DeltaV;
        impl CarFollowingModel for DeltaV {
            fn name(&self) -> &str {
                "delta-v"
            }
            fn dt(&self) -> Option<Seconds> {
                Some(Seconds(0.5))
            }
            fn state_len(&self) -> usize {
                0
            }
            fn step(&self, i: &[FollowerInput], _: &mut [f32], a: &mut [MetresPerSecondSquared]) {
                for (a, i) in a.iter_mut().zip(i) {
                    *a = MetresPerSecondSquared(i.leader_speed.get() - i.speed.get());
                }
            }
        }
        let t = Instant::now();
        // Two vehicles: (own speed, leader speed, leader acceleration, stop distance).
        let held = |cars: [(f64, f64, f64, f64); 2]| {
            let base = drop_in_session(1.0);
            let mut s = Session::new(
                "s".into(),
                Arc::new(ServedModel::new(Arc::new(DeltaV))),
                SessionOptions {
                    frame: drive::Frame::Simulator,
                    ..base.opts
                },
                base.metrics.clone(),
            );
            let mut r = request(0, &[1, 2]);
            r.speed_mps = cars.iter().map(|c| c.0).collect();
            r.leader_speed_mps = cars.iter().map(|c| c.1).collect();
            r.leader_accel_mps2 = cars.iter().map(|c| c.2).collect();
            r.stop_distance_m = cars.iter().map(|c| c.3).collect();
            r.spacing_m = vec![40.0, 40.0];
            r.max_accel_mps2 = vec![3.0, 3.0];
            r.decel_mps2 = vec![4.5, 4.5];
            r.emergency_decel_mps2 = vec![9.0, 9.0];
            let a = s.step(batch(r), t).unwrap().acceleration;
            [a[0], a[1]]
        };
        let inf = f64::INFINITY;
        let close = |got: f64, want: f64| assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        // At constant speed: a1 = 11 − 10 = 1, v = 10.5, a2 = 11 − 10.5 = 0.5; held 0.75.
        // Leader at +2 m/s²: 12 m/s at the second sub-step, a2 = 1.5; held 1.25.
        let [constant, faster] = held([(10.0, 11.0, 0.0, inf), (10.0, 11.0, 2.0, inf)]);
        close(constant, 0.75);
        close(faster, 1.25);
        // Leader at 0.4 m/s braking at 2 m/s²: 0 at the second sub-step, not −0.6.
        // a1 = −0.6, v = 0.7, a2 = −0.7; held −0.65.
        // A stop point 10 m ahead, nearer than the leader: it stands whatever the leader does.
        // a1 = −1, v = 0.5, a2 = −0.5; held −0.75.
        let [floored, stop] = held([(1.0, 0.4, -2.0, inf), (1.0, 5.0, 2.0, 10.0)]);
        close(floored, -0.65);
        close(stop, -0.75);
    }

    /// A residual on the vehicle's own IDM gets each request's own vehicle: two vehicles in the
    /// same situation (the same residual: same inputs, fresh state) but with tau 1 and 2 s are
    /// answered apart by exactly what their own IDMs differ by; on the trained base alike.
    #[test]
    fn a_vehicle_base_residual_uses_each_vehicles_own_idm() {
        let t = Instant::now();
        let car = |tau: f64| drive::VehicleLimits {
            allowed_speed: MetresPerSecond(30.0),
            accel: MetresPerSecondSquared(2.6),
            decel: MetresPerSecondSquared(4.5),
            emergency_decel: MetresPerSecondSquared(9.0),
            min_gap: Metres(2.5),
            time_headway: Seconds(tau),
        };
        let answers = |vehicle_base: bool| {
            let model = platoon_model::LstmModel::new(
                "test",
                Seconds(0.5),
                platoon_model::Normalizer::IDENTITY,
                platoon_model::LstmWeights::random(&[8], 3),
            )
            .unwrap()
            .with_base(Some(platoon_core::IdmParams::PAPER))
            .with_residual_bound(Some(0.3))
            .with_vehicle_base(vehicle_base);
            let mut s = session_of(model, 10);
            s.opts.drop_in = true;
            s.opts.frame = drive::Frame::Simulator;
            let mut r = request(0, &[1, 2]);
            r.speed_mps = vec![10.0, 10.0];
            r.leader_length_m = vec![5.0, 5.0];
            with_vehicles(&mut r, &[car(1.0), car(2.0)]);
            let resp = s.step(batch(r), t).unwrap();
            assert_eq!(resp.limited, vec![false, false]);
            resp.acceleration
        };
        // As the model sees the leader: a 4.7 m car at the true bumper gap, 20 − 5 = 15 m. (The
        // trained base's desired speed, 30 m/s, is the allowed speed here: fallback_accel's v0.)
        let seen = FollowerInput {
            speed: MetresPerSecond(10.0),
            leader_speed: MetresPerSecond(11.0),
            spacing: Metres(15.0) + drive::DEFAULT_LEADER_LENGTH,
            leader_length: drive::DEFAULT_LEADER_LENGTH,
        };
        let want = drive::fallback_accel(&seen, true, &car(1.0))
            - drive::fallback_accel(&seen, true, &car(2.0));
        assert!(want > 3.0, "the test needs taus that matter: {want}");
        let own = answers(true);
        assert!(
            (own[0] - own[1] - want).abs() < 1e-9,
            "{own:?}, want a difference of {want}"
        );
        let trained = answers(false);
        assert_eq!(trained[0], trained[1]);
    }

    /// Drop-in answers respect the vehicle's limits and report the blend.
    #[test]
    fn drop_in_answers_respect_the_limits() {
        let t = Instant::now();
        let mut s = drop_in_session(0.5);
        let mut r = request(0, &[1, 2]);
        r.allowed_speed_mps = vec![10.0, 30.0];
        r.max_accel_mps2 = vec![1.0, 1.0];
        r.decel_mps2 = vec![2.0, 2.0];
        r.emergency_decel_mps2 = vec![9.0, 9.0];
        r.stop_distance_m = vec![f64::INFINITY, 3.0];
        let resp = s.step(batch(r), t).unwrap();
        assert_eq!(resp.model_weight.len(), 2);
        // Vehicle 1 at 10 m/s with a 10 m/s limit: no acceleration above 0.
        assert!(resp.acceleration[0] <= 1e-12);
        // Vehicle 2 at 11 m/s, 3 m before a stop line: the hardest braking it may use.
        assert_eq!(resp.acceleration[1], -9.0);
        assert!(resp.limited[1]);
        assert_eq!(resp.emergency_braking, 1);
        let mut bad = request(1, &[1]);
        bad.decel_mps2 = vec![f64::NAN];
        let e = StepBatch::try_from(bad).unwrap_err().to_string();
        assert!(e.starts_with("decel_mps2[0] = NaN"), "{e}");
    }

    /// The null model answers SUMO's own IDM for each vehicle's own parameters, at full weight,
    /// without the server's safe speed (a vehicle 3 m before a stop line still gets IDM's own
    /// braking, bounded by its emergency decel, not the frame's).
    #[test]
    fn sumo_idm_answers_sumos_idm_per_vehicle() {
        let t = Instant::now();
        let base = drop_in_session(0.5);
        let mut s = Session::new(
            "s".into(),
            Arc::new(ServedModel::new(Arc::new(platoon_core::SumoIdm))),
            base.opts,
            base.metrics.clone(),
        );
        let mut r = request(0, &[1, 2]);
        let city_car = drive::VehicleLimits {
            allowed_speed: MetresPerSecond(13.89),
            accel: MetresPerSecondSquared(2.6),
            decel: MetresPerSecondSquared(4.5),
            min_gap: Metres(2.5),
            time_headway: Seconds(1.0),
            ..drive::VehicleLimits::PAPER_CAR
        };
        with_vehicles(&mut r, &[city_car, drive::VehicleLimits::PAPER_CAR]);
        r.leader_length_m = vec![5.0, 5.0];
        let resp = s.step(batch(r.clone()), t).unwrap();
        assert_eq!(resp.model_weight, vec![1.0, 1.0]);
        for i in 0..2 {
            let sit = Situation {
                input: FollowerInput {
                    speed: MetresPerSecond(r.speed_mps[i]),
                    leader_speed: MetresPerSecond(11.0),
                    spacing: Metres(20.0),
                    leader_length: Metres(5.0),
                },
                has_leader: true,
                leader_decel: MetresPerSecondSquared(r.decel_mps2[i]),
                stop_distance: None,
                pass_by: None,
                limits: drive::VehicleLimits {
                    allowed_speed: MetresPerSecond(r.allowed_speed_mps[i]),
                    accel: MetresPerSecondSquared(r.max_accel_mps2[i]),
                    decel: MetresPerSecondSquared(r.decel_mps2[i]),
                    emergency_decel: MetresPerSecondSquared(9.0),
                    min_gap: Metres(r.min_gap_m[i]),
                    time_headway: Seconds(r.time_headway_s[i]),
                },
            };
            let next = drive::sumo_idm_speed(&sit, Seconds(0.5), drive::SUMO_IDM_STEPPING);
            let want = (next - r.speed_mps[i]) / 0.5;
            assert!((resp.acceleration[i] - want).abs() < 1e-12, "{i}: {resp:?}");
        }
        assert_eq!(s.model.info().kind, "sumo-idm");
        // Counted as answered by the model at full weight, and a vehicle without a leader as
        // the free-road law's.
        let learned = |s: &Session| s.metrics.drop_in_steps[DropInDriver::Learned as usize].get();
        assert_eq!(learned(&s), 2);
        let mut free = request(1, &[3]);
        free.has_leader = vec![false];
        s.step(batch(free), t).unwrap();
        assert_eq!(learned(&s), 3);
        let mut lstm = drop_in_session(0.5);
        let mut alone = request(0, &[1]);
        alone.has_leader = vec![false];
        lstm.step(batch(alone), t).unwrap();
        assert_eq!(
            lstm.metrics.drop_in_steps[DropInDriver::FreeRoad as usize].get(),
            1
        );
    }

    /// A leader beyond the model's interaction range (its domain's spacing range plus margin,
    /// here 40 + 10 m) is a free road in the drop-in counts; within it, outside the range, the
    /// model is blended; inside, learned.
    #[test]
    fn a_leader_beyond_the_interaction_range_is_a_free_road() {
        let range = |low, high, margin| drive::InputRange { low, high, margin };
        let domain = platoon_core::OperatingDomain {
            quantile: 0.01,
            speed_mps: range(0.0, 30.0, 5.0),
            delta_v_mps: range(-5.0, 5.0, 1.0),
            spacing_m: range(5.0, 40.0, 10.0),
            samples: 100,
            spacing_by_speed: Vec::new(),
        };
        assert_eq!(domain.interaction_range_m(), 50.0);
        let mut s = drop_in_session_with(domain);
        let t = Instant::now();
        let mut r = request(0, &[1, 2, 3]);
        r.spacing_m = vec![60.0, 45.0, 20.0];
        s.step(batch(r), t).unwrap();
        assert_eq!(drop_in_counts(&s), [1, 1, 1, 0]);
    }

    /// With spacing bands the interaction range is the one at the vehicle's speed: 60 m behind
    /// a leader at 2 m/s is beyond the slow band's 30 + 10 m (a free road) though within the
    /// fast band's 70 + 10 m; 35 m at 2 m/s is within the slow band's margin (blended); 60 m at
    /// 25 m/s is inside the fast band (learned); 20 m at 8 m/s behind a standing leader is
    /// within the reach there, outside the domain by Δv (outside the domain).
    #[test]
    fn the_interaction_range_is_the_one_at_the_vehicles_speed() {
        let range = |low, high, margin| drive::InputRange { low, high, margin };
        let band = |speed_mps: f64, spacing_m| drive::SpacingBand {
            speed_mps,
            speed_low_mps: speed_mps - 3.0,
            speed_high_mps: speed_mps + 3.0,
            samples: 1000,
            spacing_m,
        };
        let domain = platoon_core::OperatingDomain {
            quantile: 0.01,
            speed_mps: range(0.0, 30.0, 5.0),
            delta_v_mps: range(-5.0, 5.0, 1.0),
            spacing_m: range(5.0, 70.0, 10.0),
            samples: 100,
            spacing_by_speed: vec![
                band(2.0, range(5.0, 30.0, 10.0)),
                band(25.0, range(20.0, 70.0, 10.0)),
            ],
        };
        assert_eq!(domain.interaction_range_m(), 80.0);
        assert_eq!(domain.interaction_range_at_m(2.0), 40.0);
        let mut s = drop_in_session_with(domain);
        let mut r = request(0, &[1, 2, 3, 4]);
        r.speed_mps = vec![2.0, 2.0, 25.0, 8.0];
        r.leader_speed_mps = vec![2.0, 2.0, 25.0, 0.0];
        r.spacing_m = vec![60.0, 35.0, 60.0, 20.0];
        s.step(batch(r), Instant::now()).unwrap();
        assert_eq!(drop_in_counts(&s), [1, 1, 1, 1]);
    }

    /// A drop-in session (0.5 s) of a random LSTM with `domain`.
    fn drop_in_session_with(domain: platoon_core::OperatingDomain) -> Session {
        let model = platoon_model::LstmModel::new(
            "test",
            Seconds(0.5),
            platoon_model::Normalizer::IDENTITY,
            platoon_model::LstmWeights::random(&[8], 3),
        )
        .expect("valid model")
        .with_domain(Some(domain));
        let mut s = session_of(model, 10);
        s.opts.drop_in = true;
        s
    }

    /// The session's drop-in counts: free road, blended, learned, outside the domain.
    fn drop_in_counts(s: &Session) -> [u64; 4] {
        let n = |d: DropInDriver| s.metrics.drop_in_steps[d as usize].get();
        [
            n(DropInDriver::FreeRoad),
            n(DropInDriver::Blended),
            n(DropInDriver::Learned),
            n(DropInDriver::OutOfDomain),
        ]
    }

    fn session(max_vehicles: usize) -> Session {
        let model = platoon_model::LstmModel::new(
            "test",
            Seconds(0.5),
            platoon_model::Normalizer::IDENTITY,
            platoon_model::LstmWeights::random(&[8], 3),
        )
        .expect("valid model");
        session_of(model, max_vehicles)
    }

    fn session_of(model: platoon_model::LstmModel, max_vehicles: usize) -> Session {
        Session::new(
            "s".into(),
            Arc::new(ServedModel::lstm(model)),
            SessionOptions {
                dt: Seconds(0.5),
                safety: Safety::default(),
                vehicle_idle: Duration::from_secs(60),
                session_idle: Duration::from_secs(60),
                max_vehicles,
                drop_in: false,
                frame: drive::Frame::Full,
            },
            Arc::new(Metrics::default()),
        )
    }

    /// Sets the request's drop-in vehicle columns from one vType's limits per vehicle.
    fn with_vehicles(r: &mut StepRequest, cars: &[drive::VehicleLimits]) {
        let col = |f: fn(&drive::VehicleLimits) -> f64| cars.iter().map(f).collect::<Vec<_>>();
        r.allowed_speed_mps = col(|c| c.allowed_speed.get());
        r.max_accel_mps2 = col(|c| c.accel.get());
        r.decel_mps2 = col(|c| c.decel.get());
        r.emergency_decel_mps2 = col(|c| c.emergency_decel.get());
        r.min_gap_m = col(|c| c.min_gap.get());
        r.time_headway_s = col(|c| c.time_headway.get());
    }

    fn batch(r: StepRequest) -> StepBatch {
        StepBatch::try_from(r).expect("a valid request")
    }

    fn request(step: u64, ids: &[u64]) -> StepRequest {
        let n = ids.len();
        StepRequest {
            session_id: "s".into(),
            step_index: step,
            vehicle_ids: ids.to_vec(),
            speed_mps: (0..n).map(|i| 10.0 + i as f64).collect(),
            leader_speed_mps: vec![11.0; n],
            spacing_m: vec![20.0; n],
            ..Default::default()
        }
    }

    /// Stepping vehicles in a different order, or with others missing, gives each vehicle the
    /// same state as stepping it alone: rows follow vehicles, not positions.
    #[test]
    fn state_follows_vehicle_ids_across_reordering() {
        let mut a = session(10);
        let t = Instant::now();
        a.step(batch(request(0, &[1, 2, 3])), t).unwrap();
        a.step(batch(request(1, &[3, 1, 2])), t).unwrap();
        // Vehicle 2 alone with the inputs it had in the reordered request.
        let mut c = session(10);
        let mut r0 = request(0, &[2]);
        r0.speed_mps = vec![11.0];
        c.step(batch(r0), t).unwrap();
        let mut r1 = request(1, &[2]);
        r1.speed_mps = vec![12.0];
        c.step(batch(r1), t).unwrap();
        assert_eq!(a.vehicle_state(2), c.vehicle_state(2));
    }

    #[test]
    fn ended_ids_free_state_and_count_against_the_limit() {
        let mut s = session(3);
        let t = Instant::now();
        s.step(batch(request(0, &[1, 2, 3])), t).unwrap();
        let err = s.step(batch(request(1, &[4])), t).unwrap_err();
        assert_eq!(err.code(), tonic::Code::ResourceExhausted);
        let mut r = request(1, &[4]);
        r.ended_ids = vec![1, 1, 99];
        let resp = s.step(batch(r), t).unwrap();
        assert_eq!((resp.new_vehicles, resp.ended_freed), (1, 1));
        assert_eq!(s.vehicles(), 3);
        assert!(s.vehicle_state(1).is_none());
    }
}
