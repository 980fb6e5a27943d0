//! Bank switches as record scripts write them (`"bank_switches"` in `esk record` files): the
//! bank by name, the half-life optional.

use std::path::{Path, PathBuf};

use esk_core::Setup;
use esk_core::banks::{BankSwitch, check_lane, insert};
use esk_core::inertialize::DEFAULT_HALF_LIFE_S;
use serde::Deserialize;

/// One switch: `[frame, "bank"]`, or `{"frame": f, "bank": "run", "half_life_s": 0.3}`.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum ScriptSwitch {
    /// `[frame, "bank"]`, with the default half-life.
    Pair(f64, String),
    /// Every field named.
    Full(FullSwitch),
}

/// A switch with its fields named.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FullSwitch {
    /// Scene frame of the switch.
    pub frame: f64,
    /// The bank's name.
    pub bank: String,
    /// Seconds in which the difference from the old bank halves (default 0.15; 0: a cut).
    #[serde(default)]
    pub half_life_s: Option<f64>,
}

/// A script's switch that cannot be played, named by its index.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: bank_switches[{index}]: {message}")]
pub struct SwitchError {
    /// The script.
    pub path: PathBuf,
    /// The switch's index in the script.
    pub index: usize,
    /// What is wrong with it.
    pub message: String,
}

/// `lane` with the script's switches put in (one at a switch's frame is replaced), checked
/// against `setup`'s banks. `path` names the script in errors.
pub fn merge_switches(
    switches: &[ScriptSwitch],
    setup: &Setup,
    lane: &[BankSwitch],
    path: &Path,
) -> Result<Vec<BankSwitch>, SwitchError> {
    let error = |index, message| SwitchError { path: path.to_owned(), index, message };
    let mut merged = lane.to_vec();
    for (index, switch) in switches.iter().enumerate() {
        let (frame, name, half_life_s) = match switch {
            ScriptSwitch::Pair(frame, name) => (*frame, name, DEFAULT_HALF_LIFE_S),
            ScriptSwitch::Full(f) => {
                (f.frame, &f.bank, f.half_life_s.unwrap_or(DEFAULT_HALF_LIFE_S))
            }
        };
        let Some(bank) = setup.bank_by_name(name) else {
            let names: Vec<&str> = setup.banks().map(|(_, b)| b.name.as_str()).collect();
            return Err(error(index, format!("no bank {name:?} (banks: {})", names.join(", "))));
        };
        let alone = [BankSwitch { frame, bank, half_life_s }];
        if let Err(e) = check_lane(&alone, |_| true) {
            // The message names switch 0 of a lane of one; the script's index says which.
            let message = e.to_string().replacen("bank switch 0: ", "", 1);
            return Err(error(index, message));
        }
        if switches[..index].iter().any(|s| frame_of(s).total_cmp(&frame).is_eq()) {
            return Err(error(index, format!("a second switch at frame {frame}")));
        }
        insert(&mut merged, alone[0]);
    }
    Ok(merged)
}

fn frame_of(switch: &ScriptSwitch) -> f64 {
    match switch {
        ScriptSwitch::Pair(frame, _) => *frame,
        ScriptSwitch::Full(f) => f.frame,
    }
}
