//! Every keyboard shortcut in one table, by mode. Keys act while no text field has focus.

use egui::Key;

use crate::action::Action;
use crate::ctx::StudioCtx;
use crate::state::{Mode, NewManipulator};

/// What a shortcut does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Shortcut {
    Undo,
    Redo,
    FrameSelection,
    Make(NewManipulator),
    SetFromSelection,
    /// The bank numbered so (0 for key 1).
    Bank(usize),
}

impl Shortcut {
    pub fn action(self) -> Action {
        match self {
            Self::Undo => Action::Undo,
            Self::Redo => Action::Redo,
            Self::FrameSelection => Action::FrameSelection,
            Self::Make(kind) => Action::MakeManipulators(kind),
            Self::SetFromSelection => Action::SetFromSelection,
            Self::Bank(index) => Action::SwitchBank(index),
        }
    }
}

/// One key of the keymap.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Binding {
    pub key: Key,
    /// Ctrl (⌘ on a Mac) held.
    pub command: bool,
    pub shift: bool,
    pub modes: &'static [Mode],
    pub shortcut: Shortcut,
    /// For people: what it does (tooltips, the README).
    pub what: &'static str,
}

const BOTH: &[Mode] = &[Mode::Perform, Mode::Design];

/// Number key `k + 1`: the bank numbered so.
const fn bank(key: Key, index: usize) -> Binding {
    Binding {
        key,
        command: false,
        shift: false,
        modes: BOTH,
        shortcut: Shortcut::Bank(index),
        what: "Perform: switch to that bank at the playhead (recorded with a take, else a \
               preview while playing); Design: edit that bank",
    }
}
const DESIGN: &[Mode] = &[Mode::Design];

/// The keymap.
pub(crate) const KEYMAP: &[Binding] = &[
    Binding {
        key: Key::Z,
        command: true,
        shift: false,
        modes: BOTH,
        shortcut: Shortcut::Undo,
        what: "undo: a pose edit first, then the document's last edit (mid-drag: the drag)",
    },
    Binding {
        key: Key::Z,
        command: true,
        shift: true,
        modes: BOTH,
        shortcut: Shortcut::Redo,
        what: "redo",
    },
    Binding {
        key: Key::Y,
        command: true,
        shift: false,
        modes: BOTH,
        shortcut: Shortcut::Redo,
        what: "redo",
    },
    Binding {
        key: Key::F,
        command: false,
        shift: false,
        modes: BOTH,
        shortcut: Shortcut::FrameSelection,
        what: "frame the selected controller",
    },
    Binding {
        key: Key::R,
        command: false,
        shift: false,
        modes: DESIGN,
        shortcut: Shortcut::Make(NewManipulator::Rotate),
        what: "the selected joints rotate (joint manipulators, R channels)",
    },
    Binding {
        key: Key::T,
        command: false,
        shift: false,
        modes: DESIGN,
        shortcut: Shortcut::Make(NewManipulator::RotateMove),
        what: "the selected joints rotate and move (T and R channels)",
    },
    Binding {
        key: Key::I,
        command: false,
        shift: false,
        modes: DESIGN,
        shortcut: Shortcut::Make(NewManipulator::Ik),
        what: "an IK handle ending at each selected joint",
    },
    Binding {
        key: Key::S,
        command: false,
        shift: false,
        modes: DESIGN,
        shortcut: Shortcut::SetFromSelection,
        what: "a set over the selected joints' manipulators",
    },
    bank(Key::Num1, 0),
    bank(Key::Num2, 1),
    bank(Key::Num3, 2),
    bank(Key::Num4, 3),
    bank(Key::Num5, 4),
    bank(Key::Num6, 5),
    bank(Key::Num7, 6),
    bank(Key::Num8, 7),
    bank(Key::Num9, 8),
];

/// The key of a shortcut in `mode`, for buttons that name it ("IK to here (I)").
pub(crate) fn key_of(shortcut: Shortcut, mode: Mode) -> Option<Key> {
    KEYMAP.iter().find(|b| b.shortcut == shortcut && b.modes.contains(&mode)).map(|b| b.key)
}

/// What a shortcut does, for its button's tooltip.
pub(crate) fn what(shortcut: Shortcut) -> &'static str {
    KEYMAP.iter().find(|b| b.shortcut == shortcut).map_or("", |b| b.what)
}

/// The actions of the shortcuts pressed this frame in `mode` (none while a text field has
/// the keyboard). A plain key a pass of bindings or learn mode took this frame is a source,
/// not a shortcut.
pub(crate) fn pressed(ctx: &StudioCtx<'_>, ui: &egui::Ui, actions: &mut Vec<Action>) {
    if ui.ctx().egui_wants_keyboard_input() {
        return;
    }
    let mode = ctx.mode;
    for binding in KEYMAP.iter().filter(|b| b.modes.contains(&mode)) {
        if !binding.command && ctx.recording.keys_taken.contains(&binding.key) {
            continue;
        }
        let pressed = ui.input(|i| {
            i.modifiers.command == binding.command
                && i.modifiers.shift == binding.shift
                && i.key_pressed(binding.key)
        });
        if pressed {
            actions.push(binding.shortcut.action());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_two_actions_share_a_key_in_a_mode() {
        for mode in [Mode::Perform, Mode::Design] {
            let keys: Vec<(Key, bool, bool)> = KEYMAP
                .iter()
                .filter(|b| b.modes.contains(&mode))
                .map(|b| (b.key, b.command, b.shift))
                .collect();
            for (k, key) in keys.iter().enumerate() {
                assert!(!keys[..k].contains(key), "{key:?} is bound twice in {mode:?}");
            }
        }
    }

    #[test]
    fn buttons_name_their_key_in_the_mode_it_works_in() {
        assert_eq!(key_of(Shortcut::Make(NewManipulator::Ik), Mode::Design), Some(Key::I));
        assert_eq!(key_of(Shortcut::Make(NewManipulator::Ik), Mode::Perform), None);
        assert_eq!(key_of(Shortcut::Redo, Mode::Perform), Some(Key::Z), "the first of two");
    }
}
