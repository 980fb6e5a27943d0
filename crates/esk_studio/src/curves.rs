//! The curves panel (the paper's graph comparison, live): the selected controller's input
//! over the timeline beside the manipulator curves its set generates, with controller keys
//! that can be added at the playhead and dragged in time and value.

use egui_plot::{Legend, Line, Plot, PlotPoint, PlotPoints, Points, VLine};
use esk_core::keys::{ControllerKey, Interpolation, KeyCurve};
use esk_core::{Command, Layer, LayerId, LayerMode, LayerSource, ManipulatorKind, SetId, SetKind};
use esk_rig::EulerOrder;

use crate::app::Studio;

/// Sampled curves of one controller, valid for one document revision.
#[derive(Debug, Default)]
pub struct CurvesState {
    cache: Option<Sampled>,
    /// A key being dragged: layer, key index, axis, and where it is now (frame, value).
    drag: Option<(LayerId, usize, usize, PlotPoint)>,
    /// Where each key's dot was drawn last frame: layer, key index, axis, screen point.
    key_dots: Vec<(LayerId, usize, usize, egui::Pos2)>,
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
type Reader = Box<dyn Fn(&esk_core::EvalBuffers) -> f64>;

impl Studio {
    /// Where key `index` of `layer` was drawn on `axis`'s curve in the curves panel last
    /// frame (points), for scripted drags.
    pub fn key_screen(&self, layer: LayerId, index: usize, axis: usize) -> Option<egui::Pos2> {
        self.curves_state
            .key_dots
            .iter()
            .find(|(l, i, a, _)| *l == layer && *i == index && *a == axis)
            .map(|d| d.3)
    }

    /// Samples the selected controller and its set's outputs at every frame.
    fn sample_curves(&mut self, set: SetId) -> Sampled {
        let frames = self.frames() as usize;
        let setup = &self.session.project().setup;
        let evaluator = self.session.evaluator();
        let slot = evaluator.slot(set);
        let mut input: [Vec<PlotPoint>; 3] = Default::default();
        let mut outputs: Vec<(String, Vec<PlotPoint>)> = Vec::new();
        // One named curve per animated channel of the set's outputs (readers hold slots only,
        // so the session is free to evaluate below).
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
        for frame in 0..frames {
            let buffers = self.session.evaluate_at(frame as f64);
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
        Sampled { revision: self.session.revision(), set, input, outputs }
    }

    /// The keyed layer of the selected controller that new keys go to: its first layer if
    /// that is keyed.
    fn key_layer(&self, set: SetId) -> Option<(LayerId, &Layer)> {
        let (id, layer) = self.session.project().performance.layers_of(set).next()?;
        matches!(layer.source, LayerSource::Keys(_)).then_some((id, layer))
    }

    /// Adds a key at the playhead with the controller where it is now.
    pub fn add_key_at_playhead(&mut self) {
        let Some(set) = self.selected else { return };
        let Some(slot) = self.session.evaluator().slot(set) else { return };
        let position = self.session.buffers().controllers[slot];
        let key = ControllerKey { frame: self.frame.round(), position, tangent: None };
        let first = self.session.project().performance.layers_of(set).next().map(|(id, _)| id);
        // A key replaces what design mode holds: the controller follows its curve again.
        self.posing.controllers.remove(&set);
        match (self.key_layer(set).map(|(id, _)| id), first) {
            (Some(layer), _) => {
                self.execute(Command::KeyAdd { layer, key });
            }
            (None, None) => {
                let name = self
                    .session
                    .project()
                    .setup
                    .set(set)
                    .map_or("keys".to_owned(), |s| format!("{} keys", s.controller_name));
                let curve = KeyCurve::new(vec![key], Interpolation::CatmullRom);
                let mode = if self.session.project().setup.is_top(set) {
                    LayerMode::Replace
                } else {
                    LayerMode::Additive
                };
                self.execute(Command::LayerAdd(Layer::new(
                    &name,
                    set,
                    LayerSource::Keys(curve),
                    mode,
                )));
            }
            (None, Some(_)) => {
                self.status =
                    "The first layer is a take: turn it into keys (Layers panel) to key it.".into();
            }
        }
    }

    pub(crate) fn curves(&mut self, ui: &mut egui::Ui) {
        let Some(set) = self.selected else {
            ui.label("Select a controller to see its curves.");
            return;
        };
        let fresh = self
            .curves_state
            .cache
            .as_ref()
            .is_some_and(|c| c.revision == self.session.revision() && c.set == set);
        if !fresh {
            let sampled = self.sample_curves(set);
            self.curves_state.cache = Some(sampled);
        }
        ui.horizontal(|ui| {
            if ui.button("Add key").on_hover_text("A controller key at the playhead").clicked() {
                self.add_key_at_playhead();
            }
            ui.label("Drag a key (dot) to move it in time and value.");
        });
        let keys: Vec<(LayerId, Vec<ControllerKey>)> = self
            .session
            .project()
            .performance
            .layers_of(set)
            .filter_map(|(id, l)| match &l.source {
                LayerSource::Keys(curve) => Some((id, curve.keys.clone())),
                LayerSource::Path(_) => None,
            })
            .collect();
        let Some(sampled) = &self.curves_state.cache else { return };
        let playhead = self.frame;
        let width = (ui.available_width() / 2.0 - 8.0).max(100.0);
        let height = ui.available_height().max(80.0);
        let mut moved: Option<(LayerId, usize, ControllerKey)> = None;
        ui.horizontal(|ui| {
            let drag = &mut self.curves_state.drag;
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
                                    Some((l, k2, a, at))
                                        if l == layer && *k2 == i && *a == axis =>
                                    {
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
            let dots = &mut self.curves_state.key_dots;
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
            self.execute(Command::KeyMove { layer, index, key });
        }
    }
}
