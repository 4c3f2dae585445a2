//! The DWM farm simulation (docs/physics/dwm.md, "Particles", "Time step" and
//! "Reference behaviours").
//!
//! One step of `dt` (default 5 s):
//! 1. `t ← t + dt`; yaw actuators move towards their targets by at most `rate · dt`.
//! 2. **Emission**: each turbine whose newest emitted particle is at least `d_p = 0.2 D` downstream
//!    of the rotor (or that has emitted none) emits its boundary particle (`x_e`, `γ_e` frozen) and
//!    recycles its oldest particle as the new boundary particle at the rotor centre, with velocity
//!    `(U, v_amb, w_amb)`. The rotors are re-sensed at the new time, and each new boundary particle
//!    gets the expanded near-wake profile from its turbine's `Ct` and `u_s = u_rotor`.
//! 3. **Motion** of the emitted particles: filtered ambient `v, w` plus the Hill-vortex drift
//!    (see [`super::meandering`]), one explicit Euler step.
//! 4. Profiles are marched to the particles' new travel distances, and rotor winds, power and `Ct`
//!    are refreshed (docs/physics/dwm.md, "Sensors").
//!
//! Yaw changes reach a wake only through particles emitted after the change, hence the ~5D/U delay
//! before a downstream rotor responds. The step allocates nothing.

use std::sync::Arc;

use super::added_turbulence::AddedTurbulence;
use super::ainslie::Ainslie;
use super::config::DwmConfig;
use super::error::DwmError;
use super::inflow::InflowField;
use super::marching::MarchLanes;
use super::meandering::{self, MIN_TRANSPORT_MS};
use super::particles::{particle_count, Particle, ParticleRing, SPACING_D};
use super::sensors::{rotor_average, rotor_nodes_m, RotorReading};
use super::setup::default_added_turbulence;
use super::wake_field::WakeSlice;
use crate::physics::layout::Layout;
use crate::physics::turbine::{induction, Turbine};

/// Number of profiles marched side by side (see [`MarchLanes`]).
pub const MARCH_LANES: usize = 16;

/// A farm of identical turbines simulated with particle-based dynamic wake meandering.
#[derive(Debug, Clone)]
pub struct DwmFarm {
    turbine: Turbine,
    config: DwmConfig,
    wd_deg: f64,
    ws_ms: f64,
    inflow: Arc<dyn InflowField>,
    added: Option<AddedTurbulence>,
    ainslie: Ainslie,
    alpha: f64,
    hubs_m: Vec<[f64; 3]>,
    rings: Vec<ParticleRing>,
    yaw_rad: Vec<f64>,
    yaw_target_rad: Vec<f64>,
    readings: Vec<RotorReading>,
    emitting: Vec<bool>,
    t_s: f64,
}

impl DwmFarm {
    /// A farm at rest at `t = 0` with zero yaw: turbines of `layout` rotated into the flow frame of
    /// `wd_deg`, mean wind `ws_ms` (must equal the inflow's), ambient `ti` for the eddy viscosity.
    /// With `config.added_turbulence` the default unit field of docs/physics/dwm.md, "Added
    /// turbulence", is generated (once per process) unless [`Self::with_added_turbulence`] supplies
    /// another.
    pub fn new(
        layout: &Layout,
        turbine: Turbine,
        wd_deg: f64,
        ws_ms: f64,
        ti: f64,
        inflow: Arc<dyn InflowField>,
        config: DwmConfig,
    ) -> Result<Self, DwmError> {
        config.validate()?;
        if !(ws_ms.is_finite() && ws_ms > 0.0 && (inflow.mean_speed_ms() - ws_ms).abs() < 1e-9) {
            return Err(DwmError::Farm(format!(
                "ws_ms = {ws_ms} must be positive and equal the inflow's mean speed {}",
                inflow.mean_speed_ms()
            )));
        }
        if !(ti.is_finite() && ti >= 0.0) {
            return Err(DwmError::Farm(format!("ti must be non-negative, got {ti}")));
        }
        let added = if config.added_turbulence {
            Some(default_added_turbulence(
                layout.len(),
                ws_ms,
                turbine.diameter_m,
            )?)
        } else {
            None
        };
        let cutoff_hz = config.cutoff.frequency_hz(ws_ms, turbine.diameter_m);
        let alpha = meandering::filter_alpha(cutoff_hz, config.dt_s)?;
        let (xs, ys) = layout.flow_frame_m(wd_deg);
        let hubs_m: Vec<[f64; 3]> = xs
            .iter()
            .zip(&ys)
            .map(|(&x, &y)| [x, y, turbine.hub_height_m])
            .collect();
        let extent_m = xs.iter().fold(f64::NEG_INFINITY, |m, &x| m.max(x))
            - xs.iter().fold(f64::INFINITY, |m, &x| m.min(x));
        let count = particle_count(extent_m, turbine.diameter_m);
        let ainslie = Ainslie::new(ti, config.march_step_r);
        let n = hubs_m.len();
        let rings = hubs_m
            .iter()
            .map(|&hub| {
                let amb = inflow.wind_ms(hub, 0.0);
                let boundary = Particle {
                    pos_m: hub,
                    vel_ms: [ws_ms, amb[1], amb[2]],
                    emitted: false,
                    x_emit_m: hub[0],
                    yaw_emit_rad: 0.0,
                    u_scale_ms: ws_ms,
                    profile: ainslie.boundary_profile(0.0),
                };
                ParticleRing::new(count, boundary)
            })
            .collect();
        let reading = RotorReading {
            wind_ms: [ws_ms, 0.0, 0.0],
            power_w: 0.0,
            ct: 0.0,
        };
        let mut farm = Self {
            turbine,
            config,
            wd_deg,
            ws_ms,
            inflow,
            added,
            ainslie,
            alpha,
            hubs_m,
            rings,
            yaw_rad: vec![0.0; n],
            yaw_target_rad: vec![0.0; n],
            readings: vec![reading; n],
            emitting: vec![true; n],
            t_s: 0.0,
        };
        farm.sense_rotors();
        farm.build_boundary_profiles();
        Ok(farm)
    }

    /// Replaces the wake-added turbulence (e.g. by a smaller field in tests) and switches it on.
    pub fn with_added_turbulence(mut self, added: AddedTurbulence) -> Self {
        self.config.added_turbulence = true;
        self.added = Some(added);
        self
    }

    /// Advances the simulation by one time step (module docs).
    pub fn step(&mut self) {
        let dt = self.config.dt_s;
        self.t_s += dt;
        self.move_yaw_actuators(dt);
        self.emit_particles();
        self.move_particles(dt);
        self.sense_rotors();
    }

    fn move_yaw_actuators(&mut self, dt: f64) {
        let max_rad = (self.config.yaw_rate_deg_s * dt).to_radians();
        for (yaw, target) in self.yaw_rad.iter_mut().zip(&self.yaw_target_rad) {
            *yaw += (target - *yaw).clamp(-max_rad, max_rad);
        }
    }

    fn emit_particles(&mut self) {
        let spacing_m = SPACING_D * self.turbine.diameter_m;
        for (i, ring) in self.rings.iter_mut().enumerate() {
            let hub = self.hubs_m[i];
            let due = ring
                .newest_emitted()
                .is_none_or(|p| p.pos_m[0] - hub[0] >= spacing_m);
            self.emitting[i] = due;
            if !due {
                continue;
            }
            let amb = self.inflow.wind_ms(hub, self.t_s);
            // Until its own profile is built below, the new boundary particle carries the one just
            // emitted, so the re-sensing sees the wake field right behind the rotor unchanged.
            let fresh = ring.emit(hub[0], self.yaw_rad[i]);
            fresh.pos_m = hub;
            fresh.vel_ms = [self.ws_ms, amb[1], amb[2]];
            fresh.x_emit_m = hub[0];
            ring.rebuild_chain();
        }
        if self.emitting.iter().any(|&e| e) {
            self.sense_rotors();
            self.build_boundary_profiles();
        }
    }

    /// Gives each turbine that just emitted a boundary profile from its current state.
    fn build_boundary_profiles(&mut self) {
        for (i, ring) in self.rings.iter_mut().enumerate() {
            if self.emitting[i] {
                let reading = self.readings[i];
                let boundary = ring.boundary_mut();
                boundary.profile = self.ainslie.boundary_profile(induction(reading.ct));
                boundary.u_scale_ms = reading.wind_ms[0];
            }
        }
    }

    fn move_particles(&mut self, dt: f64) {
        let transport_ms = self.ws_ms.max(MIN_TRANSPORT_MS);
        for ring in &mut self.rings {
            for p in ring.emitted_mut() {
                let raw = self.inflow.wind_ms(p.pos_m, self.t_s);
                p.vel_ms[1] = meandering::low_pass(p.vel_ms[1], raw[1], self.alpha);
                p.vel_ms[2] = meandering::low_pass(p.vel_ms[2], raw[2], self.alpha);
                let (du, dv) =
                    meandering::self_induced_velocity(p.centre_deficit_ms(), p.yaw_emit_rad);
                p.pos_m[0] += (transport_ms + du) * dt;
                p.pos_m[1] += (p.vel_ms[1] + dv) * dt;
                p.pos_m[2] += p.vel_ms[2] * dt;
            }
        }
        self.march_profiles();
        self.rings.iter_mut().for_each(ParticleRing::rebuild_chain);
    }

    /// Marches every emitted particle's profile to its new travel distance, [`MARCH_LANES`]
    /// profiles at a time.
    fn march_profiles(&mut self) {
        let radius_m = self.turbine.radius_m();
        let mut lanes = MarchLanes::<MARCH_LANES>::default();
        let mut owners = [(0, 0); MARCH_LANES];
        for r in 0..self.rings.len() {
            for slot in self.rings[r].emitted_slots() {
                let p = self.rings[r].particle_mut(slot);
                owners[lanes.push(&p.profile, p.travel_r(radius_m))] = (r, slot);
                if lanes.is_full() {
                    self.flush_lanes(&mut lanes, &owners);
                }
            }
        }
        self.flush_lanes(&mut lanes, &owners);
    }

    fn flush_lanes(&mut self, lanes: &mut MarchLanes<MARCH_LANES>, owners: &[(usize, usize)]) {
        lanes.march(&self.ainslie);
        for (l, &(r, slot)) in owners.iter().enumerate().take(lanes.len()) {
            lanes.store(l, &mut self.rings[r].particle_mut(slot).profile);
        }
        lanes.clear();
    }

    /// Re-senses every rotor: CGI-7 average of the wind at its nodes, its own wake excluded.
    fn sense_rotors(&mut self) {
        let radius_m = self.turbine.radius_m();
        for j in 0..self.hubs_m.len() {
            let nodes = rotor_nodes_m(self.hubs_m[j], radius_m);
            let mut node_wind = nodes.map(|p| self.inflow.wind_ms(p, self.t_s));
            for source in (0..self.rings.len()).filter(|&i| i != j) {
                if let Some(slice) = self.slice(source, nodes[0][0]) {
                    for (wind, p) in node_wind.iter_mut().zip(&nodes) {
                        let d = self.source_deficit_ms(source, &slice, *p);
                        (0..3).for_each(|c| wind[c] -= d[c]);
                    }
                }
            }
            self.readings[j] =
                RotorReading::new(&self.turbine, rotor_average(&node_wind), self.yaw_rad[j]);
        }
    }

    fn slice(&self, source: usize, x_m: f64) -> Option<WakeSlice<'_>> {
        WakeSlice::at(
            &self.rings[source],
            x_m,
            self.turbine.radius_m(),
            self.config.centre_interpolation,
        )
    }

    /// Deficit of `source` at `p_m` including its wake-added turbulence, m/s.
    fn source_deficit_ms(&self, source: usize, slice: &WakeSlice<'_>, p_m: [f64; 3]) -> [f64; 3] {
        let c = slice.contribution(p_m[1], p_m[2], self.added.is_some());
        let mut d = c.deficit_ms;
        if let Some(added) = &self.added {
            if c.turbulence_scale_ms != [0.0; 3] {
                let t = added.sample(source, p_m, self.t_s);
                (0..3).for_each(|k| d[k] += t[k] * c.turbulence_scale_ms[k]);
            }
        }
        d
    }

    /// The wind (ambient minus all wakes) at flow-frame point `p_m` at the current time, m/s.
    pub fn wind_at_ms(&self, p_m: [f64; 3]) -> [f64; 3] {
        let mut wind = self.inflow.wind_ms(p_m, self.t_s);
        for source in 0..self.rings.len() {
            if let Some(slice) = self.slice(source, p_m[0]) {
                let d = self.source_deficit_ms(source, &slice, p_m);
                (0..3).for_each(|c| wind[c] -= d[c]);
            }
        }
        wind
    }

    /// Sets the yaw target of turbine `i` (degrees); the actuator reaches it at the yaw rate.
    pub fn set_yaw_target_deg(&mut self, i: usize, yaw_deg: f64) {
        self.yaw_target_rad[i] = yaw_deg.to_radians();
    }

    /// Sets the yaw of turbine `i` at once (degrees), bypassing the actuator: for initial states and
    /// for callers that apply the rate limit themselves. Power and `Ct` follow at the next step.
    pub fn set_yaw_deg(&mut self, i: usize, yaw_deg: f64) {
        self.yaw_rad[i] = yaw_deg.to_radians();
        self.yaw_target_rad[i] = self.yaw_rad[i];
    }

    /// Current yaw of turbine `i`, degrees.
    pub fn yaw_deg(&self, i: usize) -> f64 {
        self.yaw_rad[i].to_degrees()
    }

    /// Number of turbines.
    pub fn len(&self) -> usize {
        self.hubs_m.len()
    }

    /// Whether the farm has no turbines (never true for a constructed farm).
    pub fn is_empty(&self) -> bool {
        self.hubs_m.is_empty()
    }

    /// The latest reading (rotor wind, power, Ct) of turbine `i`.
    pub fn reading(&self, i: usize) -> &RotorReading {
        &self.readings[i]
    }

    /// Power of turbine `i`, W.
    pub fn power_w(&self, i: usize) -> f64 {
        self.readings[i].power_w
    }

    /// Thrust coefficient of turbine `i`.
    pub fn ct(&self, i: usize) -> f64 {
        self.readings[i].ct
    }

    /// Rotor-averaged wind `(u, v, w)` of turbine `i`, m/s.
    pub fn rotor_wind_ms(&self, i: usize) -> [f64; 3] {
        self.readings[i].wind_ms
    }

    /// Measured wind speed of turbine `i` (docs/physics/dwm.md, "Sensors"), m/s.
    pub fn measured_ws_ms(&self, i: usize) -> f64 {
        self.readings[i].measured_speed_ms()
    }

    /// Measured wind direction of turbine `i` (docs/physics/dwm.md, "Sensors"), degrees.
    pub fn measured_wd_deg(&self, i: usize) -> f64 {
        self.readings[i].measured_direction_deg(self.wd_deg)
    }

    /// Total farm power, W.
    pub fn farm_power_w(&self) -> f64 {
        self.readings.iter().map(|r| r.power_w).sum()
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.t_s
    }

    /// Hub positions in the flow frame, m.
    pub fn hubs_m(&self) -> &[[f64; 3]] {
        &self.hubs_m
    }

    /// The turbine model.
    pub fn turbine(&self) -> &Turbine {
        &self.turbine
    }

    /// The mean wind speed, m/s.
    pub fn ws_ms(&self) -> f64 {
        self.ws_ms
    }

    /// The mean wind direction, degrees.
    pub fn wd_deg(&self) -> f64 {
        self.wd_deg
    }

    /// The centre `(y, z)` of turbine `source`'s wake at `x_m`, if the wake reaches there, m.
    pub fn wake_centre_m(&self, source: usize, x_m: f64) -> Option<[f64; 2]> {
        self.slice(source, x_m).map(|s| s.centre_m())
    }

    /// The simulation settings.
    pub fn config(&self) -> &DwmConfig {
        &self.config
    }
}
