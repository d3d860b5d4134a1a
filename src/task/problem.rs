//! A task compiled for evaluation: the model in f32, the terrain, the state where the policy starts
//! (the phases before it simulated once per run), the policy's basis table and parameter map.

use crate::dynamics::{Data, SimConfig, State, Terrain, TerrainBox};
use crate::model::Model;
use crate::policy::{KernelPolicy, MapKind, ParamMap};
use crate::sim::{Sample, Trajectory};
use crate::spatial::{Lane, Vec3, Vec3Ext};
use crate::task::phases::{scenario_start, scenario_starts_lanes};
use crate::task::robust::{RobustSpec, WorldParams};
use crate::task::system::{Stance, System, trunk_spheres};
use crate::task::{CostSpec, SearchSpec, SuccessSpec, Task, TaskError};

/// A task compiled for evaluation: the [`System`] every backend simulates, and what scoring and
/// the run around it need besides.
#[derive(Clone, Debug)]
pub struct Problem {
    pub system: System,
    pub task: Task,
    /// The joint targets held when the policy begins (what the initial weights hold): the last
    /// phase's target, or the scenario's pose when there is no phase.
    pub initial_pose: Vec<f64>,
    /// What happened before the policy (the settle or fall phases), one sample per step.
    pub prelude: Trajectory,
    /// Indices of the foot spheres named by the success spec's `feet_on_ground`.
    pub goal_feet: Vec<usize>,
    /// The map of the first CMA-ES run (`search.start_map`), when it differs from `map`.
    pub start_map: Option<ParamMap>,
}

fn invalid(task: &Task, message: String) -> TaskError {
    TaskError::Invalid {
        task: task.name.clone(),
        message,
    }
}

/// A goal height the trunk cannot reach with a foot on the ground is refused with the range.
fn check_reach(task: &Task, model: &Model<f64>) -> Result<(), TaskError> {
    let top = crate::robot::reach::max_trunk_height(model);
    let stand = crate::robot::reach::standing_height(model);
    let heights = [
        ("goal.height", Some(task.goal.height)),
        ("success.height_min", task.success.height_min),
    ];
    for (field, h) in heights {
        if let Some(h) = h
            && !model.foot_spheres().is_empty()
            && h > top
        {
            return Err(invalid(
                task,
                format!(
                    "{field} = {h} m is out of the robot's reach: with a foot on the ground its \
                     trunk is at most {top:.3} m high (its legs stretched; it stands at {stand:.3} \
                     m); give a height in (0, {top:.3}] m, or relative to its standing height as \
                     {{ stand = x }}"
                ),
            ));
        }
    }
    Ok(())
}

impl Problem {
    /// Loads the task's model and simulates its phases.
    pub fn new(task: &Task) -> Result<Self, TaskError> {
        let model64 = task.load_model()?;
        crate::task::step_check::check_step(task, &model64).map_err(|m| invalid(task, m))?;
        check_reach(task, &model64)?;
        let model: Model<f32> = model64.cast();
        if !model.spheres.is_empty() && model.foot_spheres().is_empty() {
            return Err(invalid(
                task,
                "no contact sphere of the robot is a foot (none on a link named *foot*): a task \
                 needs feet on the ground; give the feet sphere <collision> shapes"
                    .to_string(),
            ));
        }
        if model.spheres.is_empty() {
            // Nothing would touch the ground: every rollout falls for its whole horizon.
            return Err(invalid(
                task,
                "the robot has no collision shapes, so nothing of it touches the ground; give its \
                 feet and trunk <collision> shapes (a collision mesh counts where its file is found: --package-path)"
                    .to_string(),
            ));
        }
        let cfg = SimConfig::<f32> {
            terrain: Terrain::<f32> {
                ground: true,
                boxes: task
                    .scenario
                    .boxes
                    .iter()
                    .map(|b| TerrainBox {
                        center: Vec3::from_f64(b.center),
                        half_extents: Vec3::from_f64([
                            b.size[0] / 2.0,
                            b.size[1] / 2.0,
                            b.size[2] / 2.0,
                        ]),
                    })
                    .collect(),
            },
            ..task.sim.config().cast()
        };
        let nominal = WorldParams::nominal(&task.sim, model.nbody(), model.nq());
        let feet = model.foot_spheres();
        let mut prelude = Trajectory {
            joint_names: model.joints.iter().map(|j| j.name.clone()).collect(),
            foot_names: feet
                .iter()
                .map(|&s| model.spheres[s].link.clone())
                .collect(),
            samples: vec![],
            finite: true,
        };
        let (state, held) = scenario_start(task, &model, &cfg, &nominal, Some(&mut prelude))?;
        let pose: Vec<f64> = held.iter().map(|&v| v as f64).collect();
        let policy = KernelPolicy {
            kernels: task.policy.kernels,
            sigma: task.policy.sigma,
            horizon: task.policy.horizon,
        };
        let steps = (policy.horizon / cfg.dt as f64).round() as usize;
        let basis = policy.basis_table(cfg.dt as f64, steps);
        let map_for = |kind| {
            ParamMap::new(kind, &model.mirror_pairs, model.nq(), policy.kernels)
                .map_err(|e| invalid(task, e.to_string()))
        };
        let map = map_for(task.policy.map)?;
        // A foot link's contact is its foot sphere (ANYmal's foot link carries its shank
        // adapter's spheres too); another link's, its first sphere.
        let sphere_of = |what: &str, name: &String| {
            let on_link = |foot: bool| {
                model
                    .spheres
                    .iter()
                    .position(|s| &s.link == name && (s.is_foot || !foot))
            };
            on_link(true).or_else(|| on_link(false)).ok_or_else(|| {
                invalid(
                    task,
                    format!("{what} names '{name}', which has no collision sphere"),
                )
            })
        };
        let goal_feet = task
            .success
            .feet_on_ground
            .iter()
            .map(|n| sphere_of("success.feet_on_ground", n))
            .collect::<Result<Vec<_>, _>>()?;
        let support_feet = task
            .success
            .support_feet
            .iter()
            .map(|n| sphere_of("success.support_feet", n))
            .collect::<Result<Vec<_>, _>>()?;
        let start_map = task
            .search
            .start_map
            .map(map_for)
            .transpose()?
            .filter(|m| m.policy_of_joint != map.policy_of_joint);
        Ok(Self {
            system: System {
                trunk_spheres: trunk_spheres(&model),
                feet,
                support_feet,
                foot_force_limit: task
                    .success
                    .max_foot_force
                    .map_or(f32::INFINITY, |f| f as f32),
                limit_grace_steps: (task.success.limit_grace / cfg.dt as f64).round() as usize,
                still_steps: ((task.success.still_window / cfg.dt as f64).round() as usize)
                    .min(steps),
                limit_margin: task.cost.limit_margin as f32,
                friction_ratio: if task.cost.friction_excess > 0.0 {
                    task.cost.friction_ratio as f32
                } else {
                    0.0
                },
                stance: Stance::of(task, cfg.dt as f64, steps),
                model,
                cfg,
                start: state,
                held,
                delay_steps: 0,
                effort_scale: 1.0,
                gain_scale: 1.0,
                policy,
                map,
                basis,
                steps,
                kp: task.policy.kp as f32,
                kd: task.policy.kd as f32,
                settle_window: task.cost.settle_window,
            },
            task: task.clone(),
            initial_pose: pose,
            prelude,
            goal_feet,
            start_map,
        })
    }

    /// The system in world `params`: the model's masses and torque limits scaled, the trunk's
    /// centre of mass moved, the contact and gains changed, and the phases before the policy
    /// simulated again from the noisy initial state (a delay applies from the policy on).
    pub fn world(&self, params: &WorldParams) -> Result<System, TaskError> {
        self.world_recorded(params, None)
    }

    /// [`Problem::world`], with the world's phases before the policy appended to `record`.
    pub fn world_recorded(
        &self,
        params: &WorldParams,
        record: Option<&mut Trajectory>,
    ) -> Result<System, TaskError> {
        let mut world = self.world_before_phases(params);
        (world.start, world.held) =
            scenario_start(&self.task, &world.model, &world.cfg, params, record)?;
        Ok(world)
    }

    /// [`Problem::world`] of each of `params` (at most `L::LANES`), their phases simulated
    /// together, one world per lane: the same systems, bit for bit.
    #[inline(always)]
    pub fn worlds_in_lanes<L: Lane<Elem = f32>>(
        &self,
        params: &[WorldParams],
    ) -> Vec<Result<System, TaskError>> {
        let worlds: Vec<System> = params.iter().map(|p| self.world_before_phases(p)).collect();
        let inputs: Vec<_> = worlds
            .iter()
            .zip(params)
            .map(|(w, p)| (&w.model, &w.cfg, p))
            .collect();
        let starts = scenario_starts_lanes::<L>(&self.task, &inputs);
        worlds
            .into_iter()
            .zip(starts)
            .map(|(mut world, start)| {
                (world.start, world.held) = start?;
                Ok(world)
            })
            .collect()
    }

    /// The system in world `params` with the nominal world's start (its phases not simulated).
    fn world_before_phases(&self, params: &WorldParams) -> System {
        let mut world = self.system.clone();
        let model = &mut world.model;
        for b in 0..model.nbody() {
            let (scale, offset) = if b == 0 {
                (params.trunk_mass_scale, params.trunk_com_offset)
            } else {
                (
                    params.link_mass_scale.get(b - 1).copied().unwrap_or(1.0),
                    [0.0; 3],
                )
            };
            if scale == 1.0 && offset == [0.0; 3] {
                continue;
            }
            // Scaling the mass scales the whole spatial inertia; the COM moves rigidly with its
            // rotational inertia about the COM (in f64, then cast as the model was).
            let mut inertia = model.body_inertia[b].cast::<f64>();
            inertia.mass *= scale;
            inertia.inertia_com *= scale;
            inertia.com += Vec3::from_f64(offset);
            model.body_inertia_origin[b] = inertia.inertia_origin().cast();
            model.body_inertia[b] = inertia.cast();
        }
        let effort = params.effort_scale as f32;
        for j in &mut model.joints {
            // f32 product, as the GPU forms it.
            j.effort = (j.effort as f32 * effort) as f64;
        }
        world.cfg.contact.friction = params.friction as f32;
        world.cfg.contact.stiffness = params.contact_stiffness as f32;
        world.cfg.contact.damping = params.contact_damping as f32;
        let gain = params.gain_scale as f32;
        world.delay_steps = params.delay_steps;
        world.effort_scale = effort;
        world.gain_scale = gain;
        world.kp *= gain;
        world.kd *= gain;
        world
    }

    /// The task's own world (its `[sim]`, the model as loaded, no delay, no noise).
    pub fn nominal_world(&self) -> WorldParams {
        let m = &self.system.model;
        WorldParams::nominal(&self.task.sim, m.nbody(), m.nq())
    }

    /// World `index` of the set `ranges` draws with `seed`.
    pub fn draw_world(&self, ranges: &RobustSpec, seed: u64, index: usize) -> WorldParams {
        let m = &self.system.model;
        ranges.draw(seed, index, &self.task.sim, m.nbody(), m.nq())
    }

    /// A problem whose policy holds `targets` under PD (`kp`, `kd`) from `start` for `duration`
    /// seconds, with no cost: one kernel, a constant basis, one parameter per joint (the targets).
    /// This is how `hyq-gpu simulate` runs on the GPU backend.
    pub fn holding(
        model: Model<f32>,
        cfg: SimConfig<f32>,
        start: State<f32>,
        targets: &[f32],
        kp: f64,
        kd: f64,
        duration: f64,
    ) -> Self {
        let mut task = Task::load("rear").expect("the built-in rear task parses");
        task.name = "simulate".into();
        task.description = "hold a pose under PD".into();
        task.model = model.name.clone();
        task.scenario.phases.clear();
        task.policy.kernels = 1;
        task.policy.horizon = duration;
        task.policy.map = MapKind::Independent;
        task.policy.kp = kp;
        task.policy.kd = kd;
        task.cost = CostSpec::default();
        task.success = SuccessSpec::default();
        let policy = KernelPolicy {
            kernels: 1,
            sigma: 1.0,
            horizon: duration,
        };
        let steps = (duration / cfg.dt as f64).round() as usize;
        let joint_names: Vec<String> = model.joints.iter().map(|j| j.name.clone()).collect();
        let map = ParamMap::new(MapKind::Independent, &[], model.nq(), 1)
            .expect("an independent map needs no pairs");
        let data = Data::new(&model, cfg.terrain.ngeom());
        let prelude = Trajectory {
            joint_names,
            foot_names: vec![],
            samples: vec![Sample::record(&start, &data)],
            finite: true,
        };
        Self {
            system: System {
                trunk_spheres: trunk_spheres(&model),
                feet: model.foot_spheres(),
                support_feet: vec![],
                foot_force_limit: f32::INFINITY,
                limit_grace_steps: 0,
                still_steps: 0,
                limit_margin: 0.0,
                friction_ratio: 0.0,
                stance: Stance::default(),
                held: targets.to_vec(),
                delay_steps: 0,
                effort_scale: 1.0,
                gain_scale: 1.0,
                model,
                cfg,
                start,
                policy,
                map,
                basis: vec![1.0; steps],
                steps,
                kp: kp as f32,
                kd: kd as f32,
                settle_window: task.cost.settle_window,
            },
            task,
            initial_pose: targets.iter().map(|&v| v as f64).collect(),
            prelude,
            goal_feet: vec![],
            start_map: None,
        }
    }

    /// Where the first CMA-ES run starts: the parameters of its map (`start_map`, else `map`) that
    /// hold the initial pose. A shared policy holds the angle of the last joint it drives (the right
    /// leg's, for `mirror-left-right`), so where the legs start apart both are first driven to the
    /// right leg's pose.
    pub fn initial_start_params(&self) -> Vec<f64> {
        self.start_map
            .as_ref()
            .unwrap_or(&self.system.map)
            .holding(&self.initial_pose)
    }

    /// The start map that CMA-ES run number `restarts` (0: the first) of a stage searches, if
    /// any: the first run of a search from scratch does, and its restarts with
    /// `search.restart_in_start_map`.
    pub fn searched_start_map(
        &self,
        search: &SearchSpec,
        from_scratch: bool,
        restarts: usize,
    ) -> Option<&ParamMap> {
        self.start_map
            .as_ref()
            .filter(|_| from_scratch && (restarts == 0 || search.restart_in_start_map))
    }

    /// A parameter vector of `start_map` as the task map's: each joint takes the weights of the
    /// policy `start_map` gives it (mirrored joints get the same weights).
    pub fn expand_start_params(&self, start: &[f64]) -> Vec<f64> {
        let Some(sub) = &self.start_map else {
            return start.to_vec();
        };
        let m = self.system.map.kernels;
        let mut full = vec![0.0; self.nparams()];
        let map = &self.system.map;
        for (j, (&p, &q)) in map
            .policy_of_joint
            .iter()
            .zip(&sub.policy_of_joint)
            .enumerate()
        {
            // Joint j's weights are the same under both maps: sign_full p = sign_sub q.
            let sign = map.sign(j) * sub.sign(j);
            for (f, s) in full[p * m..(p + 1) * m]
                .iter_mut()
                .zip(&start[q * m..(q + 1) * m])
            {
                *f = sign * s;
            }
        }
        full
    }

    /// `n` deterministic candidates around the holding parameters, each weight moved by up to
    /// `amplitude` rad (inputs for throughput benchmarks).
    pub fn spread_candidates(&self, n: usize, amplitude: f64) -> Vec<Vec<f64>> {
        let x0 = self.initial_params();
        (0..n)
            .map(|r| {
                x0.iter()
                    .enumerate()
                    .map(|(i, &x)| {
                        x + amplitude * (((r * 7919 + i * 104729) % 1000) as f64 / 500.0 - 1.0)
                    })
                    .collect()
            })
            .collect()
    }

    /// Number of CMA-ES parameters.
    pub fn nparams(&self) -> usize {
        self.system.nparams()
    }

    /// The parameters that hold the initial pose (where CMA-ES starts).
    pub fn initial_params(&self) -> Vec<f64> {
        self.system.map.holding(&self.initial_pose)
    }
}
