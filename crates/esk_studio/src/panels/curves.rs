//! The curves panel (the paper's graph comparison, live): the selected controller's input
//! over the timeline beside the manipulator curves its set generates, with controller keys
//! that can be added at the playhead and dragged in time and value.

use egui_plot::{Legend, Line, Plot, PlotPoint, PlotPoints, Points, VLine};
use esk_core::{Command, EvalBuffers, LayerId, LayerSource, ManipulatorKind, SetId, SetKind};
use esk_rig::EulerOrder;
use glam::DVec3;

use crate::action::Action;
use crate::ctx::StudioCtx;

/// Sampled curves of one controller, valid for one document revision.
#[derive(Debug, Default)]
pub(crate) struct CurvesState {
    cache: Option<Sampled>,
    /// The sampler's own evaluation buffers (the session's hold what the viewport shows).
    input: Vec<DVec3>,
    buffers: Option<(u64, EvalBuffers)>,
    /// A key being dragged: layer, key index, axis, and where it is now (frame, value).
    drag: Option<(LayerId, usize, usize, PlotPoint)>,
    /// Where each key's dot was drawn last frame: layer, key index, axis, screen point.
    pub key_dots: Vec<(LayerId, usize, usize, egui::Pos2)>,
}

#[derive(Debug)]
struct Sampled {
    revision: u64,
    set: SetId,
    /// Controller input per axis: (frame, value) samples.
    input: [Vec<PlotPoint>; 3],
    /// Generated curves: name and samples (degrees for rotations, scene units otherwise).
    outputs: Vec<(String, Vec<PlotPoint>)>,
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// Reads one channel from an evaluated state.
type Reader = Box<dyn Fn(&EvalBuffers) -> f64>;

impl CurvesState {
    /// Samples the selected controller and its set's outputs at every frame.
    fn sample(&mut self, ctx: &StudioCtx<'_>, set: SetId) -> Sampled {
        let frames = ctx.frames() as usize;
        let setup = &ctx.session.project().setup;
        let evaluator = ctx.session.evaluator();
        let slot = evaluator.slot(set);
        let mut input: [Vec<PlotPoint>; 3] = Default::default();
        let mut outputs: Vec<(String, Vec<PlotPoint>)> = Vec::new();
        // One named curve per animated channel of the set's outputs (readers hold slots only).
        let mut channels: Vec<(String, Reader)> = Vec::new();
        match setup.set(set).map(|s| &s.kind).ok() {
            Some(SetKind::Individual { manipulators }) => {
                for id in manipulators {
                    let (Ok(m), Some(ms)) =
                        (setup.manipulator(*id), evaluator.manipulator_slot(*id))
                    else {
                        continue;
                    };
                    let order = match m.kind {
                        ManipulatorKind::Joint { rotate_order, .. } => rotate_order,
                        _ => EulerOrder::Xyz,
                    };
                    for (axis, name) in AXES.iter().enumerate() {
                        if m.mask.has(axis) {
                            channels.push((
                                format!("{} t{name}", m.name),
                                Box::new(move |b| b.values[ms].translation[axis]),
                            ));
                        }
                        if m.mask.has(axis + 3) {
                            channels.push((
                                format!("{} r{name}", m.name),
                                Box::new(move |b| {
                                    order.from_quat(b.values[ms].rotation)[axis].to_degrees()
                                }),
                            ));
                        }
                    }
                }
            }
            Some(SetKind::Synchronizing { children }) => {
                for child in children {
                    let (Ok(c), Some(cs)) = (setup.set(*child), evaluator.slot(*child)) else {
                        continue;
                    };
                    for (axis, name) in AXES.iter().enumerate() {
                        channels.push((
                            format!("{} {name}", c.controller_name),
                            Box::new(move |b| b.controllers[cs][axis]),
                        ));
                    }
                }
            }
            None => {}
        }
        outputs.extend(channels.iter().map(|(n, _)| (n.clone(), Vec::with_capacity(frames))));
        // Buffers sized for this evaluator (a setup edit recompiles it).
        let buffers = crate::ctx::own_buffers(&mut self.buffers, ctx.session);
        self.input.resize(evaluator.set_ids().len(), DVec3::ZERO);
        for frame in 0..frames {
            ctx.session.evaluate_into(frame as f64, &mut self.input, buffers);
            let buffers = &*buffers;
            let t = frame as f64;
            if let Some(slot) = slot {
                for (axis, samples) in input.iter_mut().enumerate() {
                    samples.push(PlotPoint::new(t, buffers.controllers[slot][axis]));
                }
            }
            for ((_, read), (_, samples)) in channels.iter().zip(&mut outputs) {
                samples.push(PlotPoint::new(t, read(buffers)));
            }
        }
        // Constant channels say nothing on a plot.
        outputs.retain(|(_, s)| {
            let (lo, hi) = s
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)));
            hi - lo > 1e-9
        });
        Sampled { revision: ctx.session.revision(), set, input, outputs }
    }
}

/// The selected controller's input over the timeline beside the curves its set generates;
/// keys added at the playhead and dragged in time and value.
pub(crate) fn curves(
    ctx: &StudioCtx<'_>,
    state: &mut CurvesState,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let Some(set) = ctx.selected() else {
        ui.label("Select a controller to see its curves.");
        return;
    };
    let fresh =
        state.cache.as_ref().is_some_and(|c| c.revision == ctx.session.revision() && c.set == set);
    if !fresh {
        let sampled = state.sample(ctx, set);
        state.cache = Some(sampled);
    }
    ui.horizontal(|ui| {
        if ui.button("Add key").on_hover_text("A controller key at the playhead").clicked() {
            actions.push(Action::AddKey);
        }
        ui.label("Drag a key (dot) to move it in time and value.");
    });
    // The keyed layers, read in place.
    let keys: Vec<(LayerId, &[esk_core::keys::ControllerKey])> = ctx
        .session
        .project()
        .performance
        .layers_of(set)
        .filter_map(|(id, l)| match &l.source {
            LayerSource::Keys(curve) => Some((id, curve.keys.as_slice())),
            LayerSource::Path(_) => None,
        })
        .collect();
    let Some(sampled) = &state.cache else { return };
    let playhead = ctx.clock.frame;
    let width = (ui.available_width() / 2.0 - 8.0).max(100.0);
    let height = ui.available_height().max(80.0);
    let mut moved: Option<(LayerId, usize, esk_core::keys::ControllerKey)> = None;
    ui.horizontal(|ui| {
        let drag = &mut state.drag;
        let response = Plot::new("controller input")
            .width(width)
            .height(height)
            .legend(Legend::default())
            .allow_drag(false)
            .x_axis_label("frame")
            .show(ui, |plot| {
                for (axis, samples) in sampled.input.iter().enumerate() {
                    plot.line(Line::new(
                        format!("input {}", AXES[axis]),
                        PlotPoints::Borrowed(samples),
                    ));
                }
                for (layer, keys) in &keys {
                    for (axis, name) in AXES.iter().enumerate() {
                        let points: Vec<[f64; 2]> = keys
                            .iter()
                            .enumerate()
                            .map(|(i, k)| match drag {
                                Some((l, k2, a, at)) if l == layer && *k2 == i && *a == axis => {
                                    [at.x, at.y]
                                }
                                _ => [k.frame, k.position[axis]],
                            })
                            .collect();
                        plot.points(Points::new(format!("keys {name}"), points).radius(4.0));
                    }
                }
                plot.vline(VLine::new("playhead", playhead));
                plot.pointer_coordinate()
            });
        let (pointer, transform) = (response.inner, response.transform);
        let dots = &mut state.key_dots;
        dots.clear();
        for (layer, keys) in &keys {
            for (i, k) in keys.iter().enumerate() {
                for axis in 0..3 {
                    let point = PlotPoint::new(k.frame, k.position[axis]);
                    dots.push((*layer, i, axis, transform.position_from_point(&point)));
                }
            }
        }
        let r = &response.response;
        if r.drag_started()
            && let Some(press) = r.interact_pointer_pos()
        {
            let mut best: Option<(f32, LayerId, usize, usize)> = None;
            for (layer, keys) in &keys {
                for (i, k) in keys.iter().enumerate() {
                    for axis in 0..3 {
                        let p = transform
                            .position_from_point(&PlotPoint::new(k.frame, k.position[axis]));
                        let d = p.distance(press);
                        if d < 10.0 && best.is_none_or(|b| d < b.0) {
                            best = Some((d, *layer, i, axis));
                        }
                    }
                }
            }
            *drag = best.map(|(_, l, i, a)| {
                let k = &keys.iter().find(|(id, _)| *id == l).expect("listed").1[i];
                (l, i, a, PlotPoint::new(k.frame, k.position[a]))
            });
        }
        if let (Some((_, _, _, at)), Some(pointer)) = (drag.as_mut(), pointer)
            && r.dragged()
        {
            *at = PlotPoint::new(pointer.x.round().max(0.0), pointer.y);
        }
        if r.drag_stopped()
            && let Some((layer, index, axis, at)) = drag.take()
            && let Some((_, list)) = keys.iter().find(|(id, _)| *id == layer)
            && let Some(old) = list.get(index)
        {
            let mut key = *old;
            key.frame = at.x;
            key.position[axis] = at.y;
            moved = Some((layer, index, key));
        }
        Plot::new("generated curves")
            .width(width)
            .height(height)
            .legend(Legend::default())
            .x_axis_label("frame")
            .show(ui, |plot| {
                for (name, samples) in &sampled.outputs {
                    plot.line(Line::new(name.clone(), PlotPoints::Borrowed(samples)));
                }
                plot.vline(VLine::new("playhead", playhead));
            });
    });
    if let Some((layer, index, key)) = moved {
        actions.push(Action::Edit(Command::KeyMove { layer, index, key }));
    }
}
