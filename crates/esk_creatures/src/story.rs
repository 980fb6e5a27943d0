//! A story across motion categories (issue #19 §5): the built-in humanoid stands, walks, runs
//! and stops — four banks, three switches. Walk and run are cycle puppets of designed gaits
//! ([`esk_core::cycle::ring_markers`]): circling the controller plays the cycle, its radius the
//! stride. Each bank also has a "travel" set that places the hips one to one with its
//! controller, so the body's path is performed, and every bank's travel layer follows it.
//!
//! The performance is what a performer would do: the walk's controller spirals out from the
//! centre of its ring as the body speeds up, the run starts at the walk's phase with the
//! stride the speed allows, and it spirals in as the body slows to the stop.

use std::f64::consts::{PI, TAU};

use glam::{DQuat, DVec3};

use crate::Creature;
use crate::demos::builtin_source;
use crate::rig::Rig;
use esk_core::banks::BankSwitch;
use esk_core::contacts::{ContactSettings, detect};
use esk_core::cycle::ring_markers;
use esk_core::performance::{Layer, LayerMode, LayerSource, RecordedPath, Timeline};
use esk_core::project::Project;
use esk_core::{BankId, Character, ManipulatorValue, Marker, MarkerOutputs, Setup};

/// Frame rate of the story.
pub const STORY_FPS: u32 = 30;
/// Seconds of each part: standing, walking, running, stopping.
pub const PARTS_S: [f64; 4] = [1.5, 4.0, 4.0, 2.5];
/// Half-life of each switch, seconds.
pub const SWITCH_HALF_LIFE_S: f64 = 0.2;
/// Markers on each gait's inner ring.
pub const GAIT_PHASES: usize = 12;

/// A designed gait: how far the stance foot travels under the hips, how long a cycle lasts,
/// the share of it a foot is down, and how low the hips ride.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gait {
    /// Stance foot travel relative to the hips, metres (front to back).
    pub stance_m: f64,
    /// Cycle length, seconds.
    pub period_s: f64,
    /// Share of the cycle each foot is on the ground.
    pub duty: f64,
    /// How far the hips ride below their rest height, metres.
    pub drop_m: f64,
    /// Swing foot lift, metres.
    pub lift_m: f64,
    /// Hands' swing front to back, metres.
    pub arm_swing_m: f64,
    /// Forward lean of the spine, radians.
    pub lean: f64,
}

impl Gait {
    /// A walk: 0.5 m of stance in 0.9 s cycles, each foot down 60 % of the time.
    pub const WALK: Self = Self {
        stance_m: 0.5,
        period_s: 0.9,
        duty: 0.6,
        drop_m: 0.06,
        lift_m: 0.08,
        arm_swing_m: 0.16,
        lean: 0.05,
    };
    /// A run: 0.6 m of stance in 0.6 s cycles, each foot down 35 % of the time.
    pub const RUN: Self = Self {
        stance_m: 0.6,
        period_s: 0.6,
        duty: 0.35,
        drop_m: 0.12,
        lift_m: 0.2,
        arm_swing_m: 0.3,
        lean: 0.16,
    };

    /// Body speed at full stride, m/s: the stance travel over the stance time.
    pub fn speed(&self) -> f64 {
        self.stance_m / (self.duty * self.period_s)
    }

    /// A foot at phase `phase` (0: touch-down) as an offset from its rest target: back along
    /// the ground under stance, then lifted forward.
    fn foot(&self, phase: f64) -> DVec3 {
        let phase = phase.rem_euclid(1.0);
        let half = self.stance_m / 2.0;
        if phase < self.duty {
            DVec3::new(0.0, self.drop_m, half - self.stance_m * phase / self.duty)
        } else {
            let s = (phase - self.duty) / (1.0 - self.duty);
            let forward = (1.0 - (PI * s).cos()) / 2.0;
            DVec3::new(
                0.0,
                self.drop_m + self.lift_m * (PI * s).sin(),
                -half + self.stance_m * forward,
            )
        }
    }
}

/// The manipulators a gait poses, by name, in the cycle sets' order.
const POSED: [&str; 7] = ["spine", "chest", "head", "l_arm_ik", "r_arm_ik", "l_leg_ik", "r_leg_ik"];

/// Hands hanging beside the hips, elbows a little bent (offset from the T-pose target, per
/// side: x mirrored).
fn hanging(side: f64, rest: DVec3) -> DVec3 {
    DVec3::new(side * 0.21, -0.06, 0.06) - rest
}

impl Rig<'_> {
    /// The pose of [`POSED`] at `phase` of `gait` (left foot touching down at 0, the right
    /// half a cycle later; each hand swings against its own side's foot).
    fn gait_pose(&self, gait: &Gait, phase: f64) -> Vec<ManipulatorValue> {
        let twist = 0.12 * (TAU * phase).sin() * gait.arm_swing_m / 0.3;
        let hand = |side: f64, name: &str, foot_phase: f64| {
            let rest = self.rest(name).translation;
            let foot = gait.foot(foot_phase).z / (gait.stance_m / 2.0);
            let swing = DVec3::new(0.0, 0.04 * foot.abs(), -gait.arm_swing_m / 2.0 * foot);
            self.target(name, hanging(side, rest) + swing, DQuat::IDENTITY)
        };
        vec![
            self.target("spine", DVec3::ZERO, DQuat::from_rotation_x(gait.lean)),
            self.target("chest", DVec3::ZERO, DQuat::from_rotation_y(twist)),
            self.target("head", DVec3::ZERO, DQuat::from_rotation_x(-gait.lean / 2.0)),
            hand(1.0, "l_arm_ik", phase),
            hand(-1.0, "r_arm_ik", phase + 0.5),
            self.target("l_leg_ik", gait.foot(phase), DQuat::IDENTITY),
            self.target("r_leg_ik", gait.foot(phase + 0.5), DQuat::IDENTITY),
        ]
    }

    /// A still pose of [`POSED`]: feet `apart` metres further out each, hands at `hands`
    /// (offset from hanging), chin `chin` radians up.
    fn still_pose(&self, apart: f64, hands: DVec3, chin: f64) -> Vec<ManipulatorValue> {
        let hand = |side: f64, name: &str| {
            let rest = self.rest(name).translation;
            let offset = hanging(side, rest) + DVec3::new(side * hands.x, hands.y, hands.z);
            self.target(name, offset, DQuat::IDENTITY)
        };
        vec![
            self.target("spine", DVec3::ZERO, DQuat::IDENTITY),
            self.target("chest", DVec3::ZERO, DQuat::IDENTITY),
            self.target("head", DVec3::ZERO, DQuat::from_rotation_x(-chin)),
            hand(1.0, "l_arm_ik"),
            hand(-1.0, "r_arm_ik"),
            self.target("l_leg_ik", DVec3::X * apart, DQuat::IDENTITY),
            self.target("r_leg_ik", DVec3::X * -apart, DQuat::IDENTITY),
        ]
    }

    /// The bank's travel set: the hips' translation is its controller's position (four
    /// markers an affine tail reproduces exactly), the hips' rotation at rest.
    fn travel(&mut self, bank: BankId, name: &str) -> esk_core::SetId {
        let hips = self.rest("hips");
        let id = self.id("hips");
        let set = self
            .setup
            .set_add_individual_in(self.character, bank, name, vec![id], hips.translation)
            .expect("the hips are free in a new bank");
        for offset in [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z] {
            let value = ManipulatorValue { translation: hips.translation + offset, ..hips };
            let marker = Marker {
                position: hips.translation + offset,
                outputs: MarkerOutputs::Pose(vec![value]),
            };
            self.setup.marker_add(set, marker).expect("apart");
        }
        set
    }

    /// The bank's pose set over [`POSED`]: a cycle puppet of `gait`, or one still pose.
    fn poses(&mut self, bank: BankId, name: &str, markers: Vec<Marker>) -> esk_core::SetId {
        let ids = POSED.iter().map(|m| self.id(m)).collect();
        let set = self
            .setup
            .set_add_individual_in(self.character, bank, name, ids, RING_CENTRE)
            .expect("the posed manipulators are free in a new bank");
        for marker in markers {
            self.setup.marker_add(set, marker).expect("apart");
        }
        set
    }
}

/// Where every pose set's controller rests, in the hips' frame: in front of the chest.
const RING_CENTRE: DVec3 = DVec3::new(0.0, 0.5, 0.7);
/// The gait rings' inner radius, metres.
const RING_RADIUS: f64 = 0.25;

/// The story's sets: per bank its travel and pose sets, and the bank ids.
struct StorySetup {
    /// The setup: banks stand, walk, run, stop.
    setup: Setup,
    /// Per bank (in story order): the bank, its travel set and its pose set.
    banks: [(BankId, esk_core::SetId, esk_core::SetId); 4],
}

fn build_setup(character: &Character) -> StorySetup {
    let built = Creature::Humanoid.build();
    let mut rig = Rig { character, setup: Setup::new() };
    for m in built.manipulators {
        rig.setup.manipulator_add(&character.skeleton, m).expect("built-in manipulators");
    }
    let stand = rig.setup.first_bank();
    rig.setup.bank_rename(stand, "stand").expect("a new name");
    let names = ["walk", "run", "stop"].map(|n| rig.setup.bank_add(n).expect("a new name"));
    let [walk, run, stop] = names;
    let ring = |rig: &Rig<'_>, gait: &Gait| {
        let poses: Vec<Vec<ManipulatorValue>> =
            (0..GAIT_PHASES).map(|k| rig.gait_pose(gait, k as f64 / GAIT_PHASES as f64)).collect();
        ring_markers(&poses, RING_CENTRE, RING_RADIUS).expect("a ring of phases")
    };
    let one = |pose: Vec<ManipulatorValue>| {
        vec![Marker { position: RING_CENTRE, outputs: MarkerOutputs::Pose(pose) }]
    };
    let stand_pose = one(rig.still_pose(0.0, DVec3::ZERO, 0.0));
    let stop_pose = one(rig.still_pose(0.05, DVec3::new(-0.05, 0.14, 0.0), 0.12));
    let (walk_ring, run_ring) = (ring(&rig, &Gait::WALK), ring(&rig, &Gait::RUN));
    let banks = [
        (stand, rig.travel(stand, "Stand travel"), rig.poses(stand, "Stand", stand_pose)),
        (walk, rig.travel(walk, "Walk travel"), rig.poses(walk, "Walk", walk_ring)),
        (run, rig.travel(run, "Run travel"), rig.poses(run, "Run", run_ring)),
        (stop, rig.travel(stop, "Stop travel"), rig.poses(stop, "Stop", stop_pose)),
    ];
    StorySetup { setup: rig.setup, banks }
}

/// Smooth 0 → 1 over `0..1` (zero slope at both ends).
fn smoothstep(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * (3.0 - 2.0 * u)
}

/// The performance, second by second: body speed (m/s), and per gait bank the stride share
/// and phase (cycles) its controller is at.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Moment {
    speed: f64,
    walk: (f64, f64),
    run: (f64, f64),
}

/// Part boundaries, seconds: walk starts, run starts, stop starts, the end.
fn boundaries() -> [f64; 4] {
    let mut t = 0.0;
    PARTS_S.map(|part| {
        t += part;
        t
    })
}

/// Speeds up over 0.8 s into the walk, 1 s across the switch into the run, and slows to a
/// stop over the run's last second. Phases integrate the gaits' own cycle rates: a stride
/// share that follows the speed keeps the cycle rate, so the stance foot stays put.
fn moments(fps: f64, frames: usize) -> Vec<Moment> {
    let [walk_at, run_at, stop_at, _] = boundaries();
    let (walk, run) = (Gait::WALK, Gait::RUN);
    let speed = |t: f64| {
        walk.speed() * smoothstep((t - walk_at) / 0.8)
            + (run.speed() - walk.speed()) * smoothstep((t - (run_at - 0.5)) / 1.0)
            - run.speed() * smoothstep((t - (stop_at - 1.0)) / 1.0)
    };
    let mut out = Vec::with_capacity(frames);
    let (mut walk_phase, mut run_phase) = (0.0, 0.0);
    for f in 0..frames {
        let t = f as f64 / fps;
        let v = speed(t);
        let walk_share = (v / walk.speed()).min(1.0);
        let run_share = (v / run.speed()).min(1.0);
        if t >= walk_at {
            walk_phase += 1.0 / (walk.period_s * fps);
        }
        if t < run_at {
            run_phase = walk_phase;
        } else {
            run_phase += 1.0 / (run.period_s * fps);
        }
        out.push(Moment { speed: v, walk: (walk_share, walk_phase), run: (run_share, run_phase) });
    }
    out
}

/// The controller position of a gait ring at stride share `share` and phase `phase`.
fn on_ring(share: f64, phase: f64) -> DVec3 {
    let angle = TAU * phase;
    RING_CENTRE + RING_RADIUS * share * DVec3::new(angle.cos(), 0.0, angle.sin())
}

/// The story: the humanoid, its banked setup and the performance (a recorded path per top
/// controller, the bank lane with three switches).
pub fn story() -> (Character, Project) {
    let character = Creature::Humanoid.build().character;
    let StorySetup { setup, banks } = build_setup(&character);
    let fps = f64::from(STORY_FPS);
    let frames = (PARTS_S.iter().sum::<f64>() * fps).round() as usize;
    let timeline =
        Timeline { fps: STORY_FPS, frames: frames as u32, loop_range: None, cyclic: false };
    let mut project =
        Project::new(builtin_source(Creature::Humanoid), setup, timeline).expect("30 fps");
    let moments = moments(fps, frames);
    let hips = character.rest_model[0].translation;
    let drops = [0.0, Gait::WALK.drop_m, Gait::RUN.drop_m, 0.0];
    let mut z = 0.0;
    let travel: Vec<f64> = moments
        .iter()
        .map(|m| {
            let here = z;
            z += m.speed / fps;
            here
        })
        .collect();
    let path =
        |positions: Vec<DVec3>| LayerSource::Path(RecordedPath { start_frame: 0.0, positions });
    for ((_, travel_set, pose_set), drop) in banks.iter().zip(drops) {
        let positions = travel.iter().map(|z| hips + DVec3::new(0.0, -drop, *z)).collect();
        let name = format!("{} path", project.setup.set(*travel_set).expect("set").name);
        let layer = Layer::new(&name, *travel_set, path(positions), LayerMode::Replace);
        project.performance.layer_add(layer).expect("a valid layer");
        let gait = |m: &Moment| match project.setup.set(*pose_set).expect("set").name.as_str() {
            "Walk" => Some(m.walk),
            "Run" => Some(m.run),
            _ => None,
        };
        if moments.iter().any(|m| gait(m).is_some()) {
            let positions = moments
                .iter()
                .map(|m| gait(m).map_or(RING_CENTRE, |(s, p)| on_ring(s, p)))
                .collect();
            let name = format!("{} circling", project.setup.set(*pose_set).expect("set").name);
            let layer = Layer::new(&name, *pose_set, path(positions), LayerMode::Replace);
            project.performance.layer_add(layer).expect("a valid layer");
        }
    }
    let [walk_at, run_at, stop_at, _] = boundaries();
    let lane = [walk_at, run_at, stop_at]
        .iter()
        .zip(&banks[1..])
        .map(|(t, (bank, _, _))| BankSwitch {
            frame: (t * fps).round(),
            bank: *bank,
            half_life_s: SWITCH_HALF_LIFE_S,
        })
        .collect();
    project.performance.bank_switches_set(lane, |_| true).expect("a valid lane");
    // The feet's contacts, found from the motion as it plays, pin the stance foot.
    let settings = ContactSettings::for_size(character.rest_extent());
    let contacts = detect(&character, &project, settings).expect("the story compiles");
    project.performance.contacts_set(contacts).expect("detected contacts are valid");
    (character, project)
}

/// What `esk demo story` checks, measured on the evaluated story (joint world positions).
#[derive(Debug, Clone, PartialEq)]
pub struct StoryFigures {
    /// Mean hips speed over the ground while standing, walking (steady) and running (steady),
    /// m/s.
    pub speeds: [f64; 3],
    /// The feet's phase difference (first harmonic of their heights), degrees, walking and
    /// running.
    pub antiphase_deg: [f64; 2],
    /// The stance foot's mean speed over the ground as a share of the body's, walking and
    /// running (the lower foot, while within 1 cm of the lowest a foot gets in the window),
    /// with the contacts pinning it.
    pub slide: [f64; 2],
    /// The same without contacts.
    pub slide_unpinned: [f64; 2],
    /// The contact spans, and the largest world speed of a foot inside one (scene units/s).
    pub contacts: (usize, f64),
    /// Every switch's continuity.
    pub switches: Vec<esk_core::banks::SwitchContinuity>,
}

impl StoryFigures {
    /// Standing still beside walking (under 1 % of the walking speed).
    pub fn stands_still(&self) -> bool {
        self.speeds[0] < 0.01 * self.speeds[1]
    }

    /// Running faster than 1.3× walking.
    pub fn runs_faster(&self) -> bool {
        self.speeds[2] > 1.3 * self.speeds[1]
    }

    /// Feet half a cycle apart (180 ± 15°) walking and running.
    pub fn in_antiphase(&self) -> bool {
        self.antiphase_deg.iter().all(|d| (d - 180.0).abs() <= 15.0)
    }
}

/// Steady windows, seconds: standing, walking, running.
fn windows() -> [(f64, f64); 3] {
    let [walk_at, run_at, stop_at, _] = boundaries();
    [(0.0, walk_at), (walk_at + 1.0, run_at - 0.6), (run_at + 0.7, stop_at - 1.0)]
}

/// Measures the story as evaluated from `project` (its own performance, not the design), and
/// again with its contacts cleared for the slide they remove.
pub fn measure(
    character: &Character,
    project: &Project,
) -> Result<StoryFigures, esk_core::CompileError> {
    let mut unpinned = project.clone();
    let none = esk_core::contacts::Contacts {
        tracks: Vec::new(),
        ..project.performance.contacts().clone()
    };
    unpinned.performance.contacts_set(none).expect("no spans");
    let without = measure_one(character, &unpinned)?;
    let mut figures = measure_one(character, project)?;
    figures.slide_unpinned = without.slide;
    figures.switches = esk_core::banks::switch_continuity(character, project)?;
    Ok(figures)
}

/// The figures measured on one playing of `project` (its switches left to [`measure`]).
fn measure_one(
    character: &Character,
    project: &Project,
) -> Result<StoryFigures, esk_core::CompileError> {
    let evaluator = esk_core::Evaluator::new(character, &project.setup)?;
    let playback = esk_core::Playback::new(&project.performance, &evaluator);
    let fps = f64::from(project.performance.timeline.fps);
    let frames = project.performance.timeline.frames as usize;
    let joint = |name: &str| character.skeleton.find(name).expect("a humanoid joint").index();
    let (hips, left, right) = (joint("hips"), joint("l_foot"), joint("r_foot"));
    let mut input = evaluator.rest_input();
    let mut buffers = evaluator.buffers();
    let mut at = Vec::with_capacity(frames);
    for f in 0..frames {
        playback.evaluate(&evaluator, f as f64, &mut input, &mut buffers);
        let p = |j: usize| buffers.model_from_joint[j].translation;
        at.push([p(hips), p(left), p(right)]);
    }
    let flat = |v: DVec3| DVec3::new(v.x, 0.0, v.z).length();
    let range =
        |(a, b): (f64, f64)| (a * fps).ceil() as usize..((b * fps) as usize).min(frames - 1);
    let speed = |w: (f64, f64)| {
        let r = range(w);
        let n = r.len().max(1) as f64;
        r.map(|f| flat(at[f + 1][0] - at[f][0]) * fps).sum::<f64>() / n
    };
    let [stand, walk, run] = windows();
    let speeds = [speed(stand), speed(walk), speed(run)];
    let antiphase = |w: (f64, f64), period_s: f64| {
        // About each foot's mean height, so a window of a fractional number of cycles does
        // not leak the mean into the harmonic.
        let harmonic = |foot: usize| {
            let mean = range(w).map(|f| at[f][foot].y).sum::<f64>() / range(w).len() as f64;
            range(w).fold(glam::DVec2::ZERO, |sum, f| {
                let angle = TAU * f as f64 / (period_s * fps);
                sum + (at[f][foot].y - mean) * glam::DVec2::new(angle.cos(), -angle.sin())
            })
        };
        let (l, r) = (harmonic(1), harmonic(2));
        (l.y.atan2(l.x) - r.y.atan2(r.x)).rem_euclid(TAU).to_degrees()
    };
    let slide = |w: (f64, f64), body: f64| {
        let ground = range(w).flat_map(|f| [at[f][1].y, at[f][2].y]).fold(f64::INFINITY, f64::min);
        let (mut sum, mut n) = (0.0, 0usize);
        for f in range(w) {
            let foot = if at[f][1].y < at[f][2].y { 1 } else { 2 };
            if at[f][foot].y < ground + 0.01 && at[f + 1][foot].y < ground + 0.01 {
                sum += flat(at[f + 1][foot] - at[f][foot]) * fps;
                n += 1;
            }
        }
        sum / n.max(1) as f64 / body
    };
    // Inside every contact span, how fast the pinned foot moves.
    let contacts = project.performance.contacts();
    let mut pinned_speed = 0.0_f64;
    let mut spans = 0;
    for track in &contacts.tracks {
        let slot = evaluator.manipulator_slot(track.manipulator);
        let Some(end) = slot.and_then(|s| evaluator.ik_end(s)) else { continue };
        let foot = if end.index() == left {
            1
        } else if end.index() == right {
            2
        } else {
            continue;
        };
        for span in &track.spans {
            spans += 1;
            for f in span.start as usize..span.end as usize {
                pinned_speed = pinned_speed.max(at[f + 1][foot].distance(at[f][foot]) * fps);
            }
        }
    }
    Ok(StoryFigures {
        speeds,
        antiphase_deg: [antiphase(walk, Gait::WALK.period_s), antiphase(run, Gait::RUN.period_s)],
        slide: [slide(walk, speeds[1]), slide(run, speeds[2])],
        slide_unpinned: [0.0; 2],
        contacts: (spans, pinned_speed),
        switches: Vec::new(),
    })
}
