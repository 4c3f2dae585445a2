//! The wake particles of one turbine: a fixed ring buffer with emission and recycling
//! (docs/physics/dwm.md, "Particles" and "Time step").
//!
//! The ring holds `Np = max(10, ⌈1.2 X_farm / d_p⌉)` particles (`d_p = 0.2 D`). Exactly one, the
//! **boundary particle**, sits at the rotor centre unemitted and carries the profile made from the
//! turbine's current state. When the newest emitted particle is at least `d_p` downstream of the
//! rotor (or none has been emitted), the boundary particle is emitted (frozen `x_e`, `γ_e`) and
//! the oldest particle of the ring is recycled as the new boundary particle. The active particles,
//! newest first, are `boundary, boundary−1, …` modulo `Np`.

use super::ainslie::Profile;

/// Particle spacing in rotor diameters.
pub const SPACING_D: f64 = 0.2;

/// One wake particle.
#[derive(Debug, Clone, PartialEq)]
pub struct Particle {
    /// Position in the flow frame, m.
    pub pos_m: [f64; 3],
    /// Filtered transport velocity `(U, v, w)` without the self-induced part, m/s.
    pub vel_ms: [f64; 3],
    /// Whether the particle has left the rotor.
    pub emitted: bool,
    /// Streamwise emission point `x_e`, m.
    pub x_emit_m: f64,
    /// Yaw of the emitting rotor at emission, rad.
    pub yaw_emit_rad: f64,
    /// Velocity scale `u_s`: the emitting rotor's waked rotor-average u at creation, m/s.
    pub u_scale_ms: f64,
    /// Deficit profile, normalised by `u_s`.
    pub profile: Profile,
}

impl Particle {
    /// Travel distance `(x − x_e)` of an emitted particle in rotor radii (0 for the boundary one).
    pub fn travel_r(&self, radius_m: f64) -> f64 {
        if self.emitted {
            ((self.pos_m[0] - self.x_emit_m) / radius_m).max(0.0)
        } else {
            0.0
        }
    }

    /// Centreline-maximum deficit `ΔU_w = u_s (1 − min U)` in m/s.
    pub fn centre_deficit_ms(&self) -> f64 {
        self.u_scale_ms * (1.0 - self.profile.min_u())
    }
}

/// Number of particles per turbine for a farm of streamwise extent `extent_m`.
pub fn particle_count(extent_m: f64, diameter_m: f64) -> usize {
    let spacing = SPACING_D * diameter_m;
    ((1.2 * extent_m / spacing).ceil() as usize).max(10)
}

/// The ring of one turbine's particles plus the strictly-increasing-x chain used for sensing.
#[derive(Debug, Clone)]
pub struct ParticleRing {
    particles: Vec<Particle>,
    boundary: usize,
    active: usize,
    /// Indices of the sensing chain, newest first, x strictly increasing.
    chain: Vec<usize>,
    /// x of the chain's particles, m.
    chain_x: Vec<f64>,
}

impl ParticleRing {
    /// A ring of `count` particles with only the boundary particle `boundary` active.
    pub fn new(count: usize, boundary: Particle) -> Self {
        let count = count.max(2);
        let particles = vec![boundary; count];
        Self {
            particles,
            boundary: 0,
            active: 1,
            chain: Vec::with_capacity(count),
            chain_x: Vec::with_capacity(count),
        }
    }

    /// Capacity of the ring.
    pub fn capacity(&self) -> usize {
        self.particles.len()
    }

    /// The ring index of the `k`-th active particle, newest (boundary) first.
    fn index(&self, k: usize) -> usize {
        let n = self.particles.len();
        (self.boundary + n - k % n) % n
    }

    /// The boundary particle.
    pub fn boundary(&self) -> &Particle {
        &self.particles[self.boundary]
    }

    /// The newest emitted particle, if any.
    pub fn newest_emitted(&self) -> Option<&Particle> {
        (self.active > 1).then(|| &self.particles[self.index(1)])
    }

    /// Emits the boundary particle at rotor x `x_rotor_m` with yaw `yaw_rad` and recycles the oldest
    /// particle (or a fresh slot while the ring fills) as the new boundary particle, returned for
    /// the caller to place and give its own profile. Until then it carries a copy of the emitted
    /// particle's profile and velocity scale.
    pub fn emit(&mut self, x_rotor_m: f64, yaw_rad: f64) -> &mut Particle {
        let old = &mut self.particles[self.boundary];
        old.emitted = true;
        old.x_emit_m = x_rotor_m;
        old.yaw_emit_rad = yaw_rad;
        let (profile, u_scale_ms) = (old.profile.clone(), old.u_scale_ms);
        self.boundary = (self.boundary + 1) % self.particles.len();
        self.active = (self.active + 1).min(self.particles.len());
        let fresh = &mut self.particles[self.boundary];
        fresh.emitted = false;
        fresh.yaw_emit_rad = 0.0;
        fresh.profile = profile;
        fresh.u_scale_ms = u_scale_ms;
        fresh
    }

    /// The boundary particle, for the farm to give it a profile.
    pub fn boundary_mut(&mut self) -> &mut Particle {
        &mut self.particles[self.boundary]
    }

    /// The active emitted particles, in no particular order, for motion.
    pub fn emitted_mut(&mut self) -> impl Iterator<Item = &mut Particle> {
        let boundary = self.boundary;
        let (n, active) = (self.particles.len(), self.active);
        self.particles
            .iter_mut()
            .enumerate()
            .filter(move |(i, _)| *i != boundary && (boundary + n - *i) % n < active)
            .map(|(_, p)| p)
    }

    /// Ring slots of the active emitted particles, newest first (not borrowing the ring).
    pub fn emitted_slots(&self) -> impl Iterator<Item = usize> {
        let (boundary, n) = (self.boundary, self.particles.len());
        (1..self.active).map(move |k| (boundary + n - k) % n)
    }

    /// The particle in ring slot `slot`.
    pub fn particle_mut(&mut self, slot: usize) -> &mut Particle {
        &mut self.particles[slot]
    }

    /// Rebuilds the sensing chain: active particles from the boundary on whose x strictly increases.
    pub fn rebuild_chain(&mut self) {
        self.chain.clear();
        self.chain_x.clear();
        for k in 0..self.active {
            let i = self.index(k);
            let x = self.particles[i].pos_m[0];
            if self.chain_x.last().is_none_or(|&last| x > last) {
                self.chain.push(i);
                self.chain_x.push(x);
            }
        }
    }

    /// x of the chain's particles (strictly increasing), m.
    pub fn chain_x(&self) -> &[f64] {
        &self.chain_x
    }

    /// The `k`-th particle of the chain.
    pub fn chain_particle(&self, k: usize) -> &Particle {
        &self.particles[self.chain[k]]
    }

    /// All active particles, newest first.
    pub fn active(&self) -> impl Iterator<Item = &Particle> {
        (0..self.active).map(|k| &self.particles[self.index(k)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn particle_at(x: f64) -> Particle {
        Particle {
            pos_m: [x, 0.0, 100.0],
            vel_ms: [10.0, 0.0, 0.0],
            emitted: false,
            x_emit_m: 0.0,
            yaw_emit_rad: 0.0,
            u_scale_ms: 10.0,
            profile: Profile::free_stream(),
        }
    }

    #[test]
    fn particle_count_follows_the_farm_extent() {
        assert_eq!(particle_count(5.0 * 178.3, 178.3), 30);
        assert_eq!(particle_count(0.0, 178.3), 10);
    }

    #[test]
    fn ring_recycles_the_oldest_particle() {
        let mut ring = ParticleRing::new(3, particle_at(0.0));
        assert!(ring.newest_emitted().is_none());
        for step in 1..=5 {
            ring.emit(0.0, 0.1).pos_m[0] = 0.0;
            ring.emitted_mut().for_each(|p| p.pos_m[0] += 10.0);
            assert!(!ring.boundary().emitted);
            assert_eq!(ring.active().count(), (step + 1).min(3));
            assert_eq!(ring.newest_emitted().unwrap().pos_m[0], 10.0);
        }
        let xs: Vec<f64> = ring.active().map(|p| p.pos_m[0]).collect();
        assert_eq!(xs, vec![0.0, 10.0, 20.0]);
        ring.rebuild_chain();
        assert_eq!(ring.chain_x(), &[0.0, 10.0, 20.0]);
    }

    #[test]
    fn chain_drops_particles_that_fall_behind() {
        let mut ring = ParticleRing::new(4, particle_at(0.0));
        for _ in 0..3 {
            ring.emit(0.0, 0.0);
            ring.emitted_mut().for_each(|p| p.pos_m[0] += 10.0);
        }
        // Make the second-newest emitted particle lag behind the newest one.
        let lagging = ring.index(2);
        ring.particles[lagging].pos_m[0] = 5.0;
        ring.rebuild_chain();
        assert_eq!(ring.chain_x(), &[0.0, 10.0, 30.0]);
    }
}
