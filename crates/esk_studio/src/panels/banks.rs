//! The Banks tab below the viewport: the setup's banks (motion categories) numbered as the
//! number keys pick them, and the bank lane as a strip over the timeline — each switch a flag
//! to drag in time, and the selected one's bank and blend to change or delete. Every change is
//! one command (`BankSwitches`, `BankAdd`, …), so Undo takes it back exactly.

use egui::{Color32, Pos2, Rect, RichText, Sense, Stroke};
use esk_core::banks::{BankSwitch, insert};
use esk_core::inertialize::DEFAULT_HALF_LIFE_S;
use esk_core::{BankId, Command};

use crate::action::Action;
use crate::ctx::StudioCtx;
use crate::view;

/// What the tab holds between frames.
#[derive(Debug, Default)]
pub(crate) struct BanksState {
    /// The name typed for a new bank, or for renaming the edited one.
    pub name: String,
    /// The switch selected on the lane (index into the lane).
    pub selected: Option<usize>,
    /// A switch being dragged: its index and the frame it is dragged to.
    pub dragging: Option<(usize, f64)>,
    /// A clip of the character to make a cycle set from, and the set's name.
    pub clip: String,
    pub cycle_name: String,
    /// The contact span selected: its track and index.
    pub span: Option<(usize, usize)>,
    /// A span edge being dragged: track, span, which end (start: `true`) and the frame.
    pub edge: Option<(usize, usize, bool, f64)>,
}

/// The lane strip's height, points.
const LANE_HEIGHT: f32 = 30.0;

/// A strip the width of the panel standing for the timeline's frames.
struct Strip {
    rect: Rect,
    frames: f64,
}

impl Strip {
    /// A strip `height` points tall on a dark ground, for a timeline of `frames` frames.
    fn new(ui: &mut egui::Ui, height: f32, frames: f64) -> (Self, egui::Painter) {
        let width = ui.available_width().max(100.0);
        let (rect, _) = ui.allocate_exact_size(egui::vec2(width, height), Sense::hover());
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 2.0, Color32::from_gray(30));
        (Self { rect, frames: frames.max(2.0) }, painter)
    }

    fn x_of(&self, frame: f64) -> f32 {
        self.rect.left() + (frame / (self.frames - 1.0)) as f32 * self.rect.width()
    }

    /// The whole frame under `x`, on the timeline.
    fn frame_of(&self, x: f32) -> f64 {
        let frame = f64::from((x - self.rect.left()) / self.rect.width()) * (self.frames - 1.0);
        frame.round().clamp(0.0, self.frames - 1.0)
    }
}

/// The banks and the lane.
pub(crate) fn banks(
    ctx: &StudioCtx<'_>,
    state: &mut BanksState,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let setup = &ctx.session.project().setup;
    let editing = ctx.selection.bank(setup);
    let playing = ctx.session.bank_at(ctx.clock.frame);
    ui.horizontal_wrapped(|ui| {
        ui.label("Banks:");
        for (k, (id, bank)) in setup.banks().enumerate() {
            let sets = setup.sets_in(id).count();
            let mut text = RichText::new(format!("{} {} ({sets})", k + 1, bank.name));
            if id == playing {
                text = text.strong();
            }
            let hover = format!(
                "Key {}: in Perform a switch to {} at the playhead, in Design edit it. {sets} \
                 sets.{}",
                k + 1,
                bank.name,
                if id == playing { " Playing at the playhead." } else { "" }
            );
            if ui.selectable_label(id == editing, text).on_hover_text(hover).clicked() {
                actions.push(Action::EditBank(id));
            }
        }
        ui.separator();
        ui.add(egui::TextEdit::singleline(&mut state.name).desired_width(90.0).hint_text("name"));
        let name = state.name.trim().to_owned();
        let ok = !name.is_empty() && setup.bank_by_name(&name).is_none();
        if ui.add_enabled(ok, egui::Button::new("Add bank")).clicked() {
            actions.push(Action::Edit(Command::BankAdd { name: name.clone() }));
            state.name.clear();
        }
        if ui.add_enabled(ok, egui::Button::new("Rename")).clicked() {
            actions.push(Action::Edit(Command::BankRename { bank: editing, name }));
            state.name.clear();
        }
        if ui.button("Delete bank").on_hover_text("A bank without sets nothing plays").clicked() {
            actions.push(Action::Edit(Command::BankRemove(editing)));
        }
        if let Some(set) = ctx.selected().filter(|s| setup.is_top(*s))
            && setup.set(set).is_ok_and(|s| s.bank != editing)
            && ui
                .button("Move set here")
                .on_hover_text("The selected top set and its hierarchy go to the edited bank")
                .clicked()
        {
            actions.push(Action::Edit(Command::SetBank { set, bank: editing }));
        }
    });
    let lane = ctx.session.project().performance.bank_switches();
    if state.selected.is_some_and(|k| k >= lane.len()) {
        state.selected = None;
    }
    switch_fields(ctx, state, ui, actions);
    strip(ctx, state, ui, actions);
    contacts(ctx, state, ui, actions);
    cycle_set(ctx, state, ui, actions);
}

/// The contacts: a bar per span on a strip per planted foot, under the lane; found again,
/// cleared, or a span deleted, each one Undo step.
fn contacts(
    ctx: &StudioCtx<'_>,
    state: &mut BanksState,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let project = ctx.session.project();
    let contacts = project.performance.contacts();
    if state.span.is_some_and(|(t, s)| contacts.tracks.get(t).is_none_or(|t| s >= t.spans.len())) {
        state.span = None;
    }
    let count: usize = contacts.tracks.iter().map(|t| t.spans.len()).sum();
    ui.horizontal(|ui| {
        ui.label(format!("Contacts: {count} spans"));
        if ui
            .button("Find contacts")
            .on_hover_text(
                "Where each planted foot is low and slow, found from the motion: pinned there",
            )
            .clicked()
        {
            actions.push(Action::DetectContacts);
        }
        if ui.add_enabled(count > 0, egui::Button::new("Clear contacts")).clicked() {
            let cleared = esk_core::contacts::Contacts { tracks: Vec::new(), ..contacts.clone() };
            actions.push(Action::Edit(Command::Contacts(cleared)));
        }
        if let Some((t, s)) = state.span {
            let span = contacts.tracks[t].spans[s];
            ui.label(format!("span {}-{}", span.start, span.end));
            if ui.button("Delete span").clicked() {
                let mut next = contacts.clone();
                next.tracks[t].spans.remove(s);
                next.tracks.retain(|t| !t.spans.is_empty());
                state.span = None;
                actions.push(Action::Edit(Command::Contacts(next)));
            }
        }
    });
    for (t, track) in contacts.tracks.iter().enumerate() {
        let name = project.setup.manipulator(track.manipulator).map_or("?", |m| m.name.as_str());
        let (strip, painter) = Strip::new(ui, 10.0, ctx.frames());
        let (rect, frames) = (strip.rect, strip.frames);
        let x_of = |frame: f64| strip.x_of(frame);
        for (s, span) in track.spans.iter().enumerate() {
            let bar = Rect::from_x_y_ranges(
                x_of(span.start)..=x_of(span.end).max(x_of(span.start) + 2.0),
                rect.y_range(),
            );
            let selected = state.span == Some((t, s));
            let colour = if selected {
                Color32::from_rgb(250, 210, 90)
            } else {
                Color32::from_rgb(120, 170, 120)
            };
            painter.rect_filled(bar, 1.0, colour);
            let response = ui
                .interact(bar, ui.scope_id().with(("contact", t, s)), Sense::click())
                .on_hover_text(format!("{name}: pinned from frame {} to {}", span.start, span.end));
            if response.clicked() {
                state.span = Some((t, s));
            }
            // Each end drags in time, between its neighbours, one Undo step on release.
            for start in [true, false] {
                let frame = match state.edge {
                    Some((et, es, estart, at)) if (et, es, estart) == (t, s, start) => at,
                    _ if start => span.start,
                    _ => span.end,
                };
                let x = x_of(frame);
                let grip =
                    Rect::from_center_size(Pos2::new(x, rect.center().y), egui::vec2(6.0, 10.0));
                let which = if start { "start" } else { "end" };
                let response = ui
                    .interact(
                        grip,
                        ui.scope_id().with(("contact edge", t, s, start)),
                        Sense::drag(),
                    )
                    .on_hover_text(format!("{name}: drag the span's {which} (frame {frame})"));
                if response.dragged()
                    && let Some(pointer) = response.interact_pointer_pos()
                {
                    let to = strip.frame_of(pointer.x);
                    let (lo, hi) = if start {
                        (s.checked_sub(1).map_or(0.0, |p| track.spans[p].end + 1.0), span.end)
                    } else {
                        (span.start, track.spans.get(s + 1).map_or(frames - 1.0, |n| n.start - 1.0))
                    };
                    state.edge = Some((t, s, start, to.clamp(lo, hi)));
                }
                if response.drag_stopped()
                    && let Some((_, _, _, to)) = state.edge.take()
                {
                    let mut next = contacts.clone();
                    let edited = &mut next.tracks[t].spans[s];
                    if start {
                        edited.start = to
                    } else {
                        edited.end = to
                    }
                    if next != *contacts {
                        state.span = Some((t, s));
                        actions.push(Action::Edit(Command::Contacts(next)));
                    }
                }
            }
        }
    }
}

/// "Cycle set": a cycle puppet from a clip of the character, in the bank edited.
fn cycle_set(
    ctx: &StudioCtx<'_>,
    state: &mut BanksState,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let setup = &ctx.session.project().setup;
    let bank = setup.bank(ctx.selection.bank(setup)).map_or("?", |b| b.name.as_str());
    ui.horizontal_wrapped(|ui| {
        ui.label("Cycle from clip");
        ui.add(
            egui::TextEdit::singleline(&mut state.clip).desired_width(200.0).hint_text("walk.bvh"),
        );
        ui.add(
            egui::TextEdit::singleline(&mut state.cycle_name).desired_width(70.0).hint_text("Walk"),
        );
        let name = state.cycle_name.trim();
        let name = if name.is_empty() { "Walk" } else { name };
        if ui
            .button(format!("Cycle set in {bank}"))
            .on_hover_text(
                "A set from the clip's cycle: its poses on a ring of markers and exaggerated on \
                 a wider one, so circling the controller plays the cycle (a clip of this \
                 character: .bvh, .glb or .amc)",
            )
            .clicked()
        {
            let path = std::path::PathBuf::from(state.clip.trim());
            actions.push(Action::CycleSet { path, name: name.to_owned() });
        }
    });
}

/// Adding a switch at the playhead, and the selected switch's bank, blend and deletion.
fn switch_fields(
    ctx: &StudioCtx<'_>,
    state: &mut BanksState,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let setup = &ctx.session.project().setup;
    let lane = ctx.session.project().performance.bank_switches();
    ui.horizontal(|ui| {
        let editing = ctx.selection.bank(setup);
        let name = setup.bank(editing).map_or("?", |b| b.name.as_str());
        if ui
            .button(format!("Switch to {name} at the playhead"))
            .on_hover_text("A switch in the lane (one at this frame is replaced)")
            .clicked()
        {
            let mut next = lane.to_vec();
            let at = insert(&mut next, BankSwitch::new(ctx.clock.frame.round(), editing));
            state.selected = Some(at);
            actions.push(Action::Edit(Command::BankSwitches(next)));
        }
        let Some(k) = state.selected else {
            ui.label(format!("{} switches; click one to edit it", lane.len()));
            return;
        };
        let switch = lane[k];
        ui.separator();
        ui.label(format!("Switch at frame {:.0} to", switch.frame));
        let mut bank = switch.bank;
        for (id, b) in setup.banks() {
            ui.selectable_value(&mut bank, id, &b.name);
        }
        let mut half_life = switch.half_life_s;
        let blend = ui
            .add(
                egui::DragValue::new(&mut half_life)
                    .range(0.0..=esk_core::banks::MAX_HALF_LIFE_S)
                    .speed(0.01)
                    .suffix(" s half-life"),
            )
            .on_hover_text(format!(
                "How fast the old bank's pose decays into the new one (0: a cut; default {DEFAULT_HALF_LIFE_S} s)"
            ));
        let mut next = lane.to_vec();
        if bank != switch.bank {
            next[k].bank = bank;
            actions.push(Action::Edit(Command::BankSwitches(next.clone())));
        } else if blend.changed() && (half_life - switch.half_life_s).abs() > 0.0 {
            next[k].half_life_s = half_life;
            actions.push(Action::Edit(Command::BankSwitches(next.clone())));
        }
        if ui.button("Delete switch").clicked() {
            next.remove(k);
            state.selected = None;
            actions.push(Action::Edit(Command::BankSwitches(next)));
        }
    });
}

/// The strip over the timeline: each bank's span in its colour, a flag per switch (click to
/// select, drag to move), the playhead.
fn strip(
    ctx: &StudioCtx<'_>,
    state: &mut BanksState,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let setup = &ctx.session.project().setup;
    let lane = ctx.session.project().performance.bank_switches();
    let (strip, painter) = Strip::new(ui, LANE_HEIGHT, ctx.frames());
    let (rect, frames) = (strip.rect, strip.frames);
    let x_of = |frame: f64| strip.x_of(frame);
    let index_of = |bank: BankId| setup.banks().position(|(id, _)| id == bank).unwrap_or(0);
    let first = setup.first_bank();
    // Each bank's span in its colour, from its switch to the next.
    let mut spans = vec![(0.0, first)];
    spans.extend(lane.iter().map(|s| (s.frame, s.bank)));
    for (k, (start, bank)) in spans.iter().enumerate() {
        let end = spans.get(k + 1).map_or(frames - 1.0, |s| s.0);
        let span = Rect::from_x_y_ranges(x_of(*start)..=x_of(end), rect.y_range());
        let colour = view::set_colour(index_of(*bank)).gamma_multiply(0.35);
        painter.rect_filled(span, 0.0, colour);
        let name = setup.bank(*bank).map_or("?", |b| b.name.as_str());
        painter.text(
            span.left_center() + egui::vec2(14.0, 0.0),
            egui::Align2::LEFT_CENTER,
            name,
            egui::FontId::proportional(12.0),
            Color32::from_gray(210),
        );
    }
    for (k, switch) in lane.iter().enumerate() {
        let frame = match state.dragging {
            Some((d, to)) if d == k => to,
            _ => switch.frame,
        };
        let x = x_of(frame);
        let flag =
            Rect::from_center_size(Pos2::new(x, rect.center().y), egui::vec2(10.0, LANE_HEIGHT));
        let response = ui
            .interact(flag, ui.scope_id().with(("bank switch", k)), Sense::click_and_drag())
            .on_hover_text(format!(
                "frame {:.0}: switch to {} (half-life {} s); drag to move",
                switch.frame,
                setup.bank(switch.bank).map_or("?", |b| b.name.as_str()),
                switch.half_life_s
            ));
        if response.clicked() || response.drag_started() {
            state.selected = Some(k);
        }
        if response.dragged()
            && let Some(pointer) = response.interact_pointer_pos()
        {
            state.dragging = Some((k, strip.frame_of(pointer.x)));
        }
        if response.drag_stopped()
            && let Some((_, to)) = state.dragging.take()
            && (to - switch.frame).abs() > 0.0
        {
            let mut moved: Vec<BankSwitch> = lane.to_vec();
            let switch = moved.remove(k);
            let at = insert(&mut moved, BankSwitch { frame: to, ..switch });
            state.selected = Some(at);
            actions.push(Action::Edit(Command::BankSwitches(moved)));
        }
        let selected = state.selected == Some(k);
        let colour = view::set_colour(index_of(switch.bank));
        painter.line_segment(
            [Pos2::new(x, rect.top()), Pos2::new(x, rect.bottom())],
            Stroke::new(if selected { 3.0 } else { 2.0 }, colour),
        );
        painter.circle_filled(
            Pos2::new(x, rect.top() + 6.0),
            if selected { 5.5 } else { 4.0 },
            colour,
        );
    }
    let head = x_of(ctx.clock.frame);
    painter.line_segment(
        [Pos2::new(head, rect.top()), Pos2::new(head, rect.bottom())],
        Stroke::new(1.0, Color32::WHITE),
    );
}
