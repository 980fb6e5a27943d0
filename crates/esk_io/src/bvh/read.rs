//! The BVH reader: a line-aware tokenizer for the HIERARCHY block and one frame per line in the
//! MOTION block. Any channel order per joint, End Sites, CRLF/LF, tabs.

use glam::DVec3;

use super::{Bvh, BvhChannel, BvhError, BvhJoint};

/// A token with the 1-based line it came from.
#[derive(Clone, Copy)]
struct Token<'a> {
    line: usize,
    text: &'a str,
}

struct Tokens<'a> {
    tokens: Vec<Token<'a>>,
    next: usize,
    last_line: usize,
}

impl<'a> Tokens<'a> {
    fn take(&mut self, inside: &'static str) -> Result<Token<'a>, BvhError> {
        let token = self.tokens.get(self.next).copied();
        self.next += 1;
        token.ok_or(BvhError::Truncated { line: self.last_line, inside })
    }

    fn expect(&mut self, word: &'static str, inside: &'static str) -> Result<Token<'a>, BvhError> {
        let token = self.take(inside)?;
        if token.text.eq_ignore_ascii_case(word) {
            Ok(token)
        } else {
            Err(BvhError::Unexpected {
                line: token.line,
                expected: word,
                found: token.text.to_owned(),
            })
        }
    }

    fn number(&mut self, what: &'static str, inside: &'static str) -> Result<f64, BvhError> {
        let token = self.take(inside)?;
        parse_number(token.text, token.line, what)
    }
}

fn parse_number(text: &str, line: usize, what: &'static str) -> Result<f64, BvhError> {
    text.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| BvhError::BadNumber {
        line,
        what,
        token: text.to_owned(),
    })
}

/// A count: digits only. Too many digits for a `usize` is out of range, not "not a number".
fn parse_count(text: &str, line: usize, what: &'static str) -> Result<usize, BvhError> {
    text.parse::<usize>().map_err(|e| match e.kind() {
        std::num::IntErrorKind::PosOverflow => {
            BvhError::OutOfRange { line, what, token: text.to_owned(), range: "too large" }
        }
        _ => BvhError::BadNumber { line, what, token: text.to_owned() },
    })
}

/// Parses BVH bytes.
pub(super) fn parse(bytes: &[u8]) -> Result<Bvh, BvhError> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| BvhError::NotText { byte_offset: e.valid_up_to() })?;
    let crlf = text.contains("\r\n");
    let lines: Vec<&str> = text.split('\n').collect();
    let motion_line = lines
        .iter()
        .position(|l| l.trim().eq_ignore_ascii_case("MOTION"))
        .ok_or(BvhError::NoMotion { line: lines.len() })?;
    let tokens: Vec<Token> = lines[..motion_line]
        .iter()
        .enumerate()
        .flat_map(|(i, l)| l.split_whitespace().map(move |text| Token { line: i + 1, text }))
        .collect();
    let mut tokens = Tokens { tokens, next: 0, last_line: motion_line + 1 };
    tokens.expect("HIERARCHY", "the header")?;
    let mut joints = Vec::new();
    let root = tokens.expect("ROOT", "HIERARCHY")?;
    parse_joint(&mut tokens, None, root.line, &mut joints)?;
    if let Some(extra) = tokens.tokens.get(tokens.next) {
        return Err(BvhError::Unexpected {
            line: extra.line,
            expected: "MOTION after the root joint",
            found: extra.text.to_owned(),
        });
    }
    let (frames, frame_time_s, motion) = parse_motion(&lines, motion_line, &joints)?;
    Ok(Bvh { joints, frames, frame_time_s, motion, crlf, root_correction: glam::DQuat::IDENTITY })
}

fn parse_joint(
    tokens: &mut Tokens,
    parent: Option<usize>,
    line: usize,
    joints: &mut Vec<BvhJoint>,
) -> Result<(), BvhError> {
    let name = tokens.take("a joint name")?;
    if joints.iter().any(|j: &BvhJoint| j.name == name.text) {
        return Err(BvhError::DuplicateJoint { line, name: name.text.to_owned() });
    }
    tokens.expect("{", "a joint")?;
    tokens.expect("OFFSET", "a joint")?;
    let offset = vector(tokens, "OFFSET")?;
    tokens.expect("CHANNELS", "a joint")?;
    let count_token = tokens.take("CHANNELS")?;
    let count = parse_count(count_token.text, count_token.line, "channel count")?;
    if count > 6 {
        return Err(BvhError::OutOfRange {
            line: count_token.line,
            what: "channel count",
            token: count_token.text.to_owned(),
            range: "0–6",
        });
    }
    let mut channels = Vec::with_capacity(count);
    for _ in 0..count {
        let token = tokens.take("CHANNELS")?;
        let channel = BvhChannel::from_name(token.text).ok_or_else(|| {
            BvhError::UnknownChannel { line: token.line, token: token.text.to_owned() }
        })?;
        if channels.contains(&channel) {
            return Err(BvhError::RepeatedChannel {
                line: token.line,
                token: token.text.to_owned(),
            });
        }
        channels.push(channel);
    }
    let index = joints.len();
    joints.push(BvhJoint { name: name.text.to_owned(), parent, offset, channels, end_site: None });
    loop {
        let token = tokens.take("a joint's children")?;
        match token.text.to_ascii_uppercase().as_str() {
            "JOINT" => parse_joint(tokens, Some(index), token.line, joints)?,
            "END" => {
                tokens.expect("Site", "End Site")?;
                tokens.expect("{", "End Site")?;
                tokens.expect("OFFSET", "End Site")?;
                let site = vector(tokens, "End Site OFFSET")?;
                tokens.expect("}", "End Site")?;
                joints[index].end_site = Some(site);
            }
            "}" => return Ok(()),
            _ => {
                return Err(BvhError::Unexpected {
                    line: token.line,
                    expected: "JOINT, End Site or }",
                    found: token.text.to_owned(),
                });
            }
        }
    }
}

fn vector(tokens: &mut Tokens, inside: &'static str) -> Result<DVec3, BvhError> {
    Ok(DVec3::new(
        tokens.number("an OFFSET value", inside)?,
        tokens.number("an OFFSET value", inside)?,
        tokens.number("an OFFSET value", inside)?,
    ))
}

/// `Frames: N`, `Frame Time: T`, then one line of values per frame.
fn parse_motion(
    lines: &[&str],
    motion_line: usize,
    joints: &[BvhJoint],
) -> Result<(usize, f64, Vec<f64>), BvhError> {
    let header = |offset: usize, label: &'static str| -> Result<(usize, &str), BvhError> {
        let index = motion_line + offset;
        let line = lines
            .get(index)
            .ok_or(BvhError::Truncated { line: index, inside: "the MOTION header" })?;
        let value = line.trim().strip_prefix(label).ok_or_else(|| BvhError::Unexpected {
            line: index + 1,
            expected: label,
            found: line.trim().to_owned(),
        })?;
        Ok((index + 1, value.trim()))
    };
    let (frames_line, frames_text) = header(1, "Frames:")?;
    let frames = parse_count(frames_text, frames_line, "frame count")?;
    let (time_line, time_text) = header(2, "Frame Time:")?;
    let frame_time_s = parse_number(time_text, time_line, "frame time")?;
    if frame_time_s <= 0.0 {
        return Err(BvhError::OutOfRange {
            line: time_line,
            what: "frame time",
            token: time_text.to_owned(),
            range: "it must be > 0 s",
        });
    }
    let width: usize = joints.iter().map(|j| j.channels.len()).sum();
    // A header may declare more frames than the file holds: refuse before allocating for them.
    let block = &lines[(motion_line + 3).min(lines.len())..];
    let lines_left = block.iter().filter(|l| !l.trim().is_empty()).count();
    if frames > lines_left {
        return Err(BvhError::FrameCount {
            line: lines.len(),
            declared: frames,
            found: lines_left,
        });
    }
    // Every value takes at least two bytes ("0 "), so the block bounds what is stored.
    let most_values = block.iter().map(|l| l.len() + 1).sum::<usize>() / 2;
    let mut motion = Vec::with_capacity(frames.saturating_mul(width).min(most_values));
    let mut found = 0;
    for (i, line) in lines.iter().enumerate().skip(motion_line + 3) {
        if line.trim().is_empty() {
            continue;
        }
        if found == frames {
            return Err(BvhError::FrameCount { line: i + 1, declared: frames, found: found + 1 });
        }
        let before = motion.len();
        for token in line.split_whitespace() {
            motion.push(parse_number(token, i + 1, "a channel value")?);
        }
        let values = motion.len() - before;
        if values != width {
            return Err(BvhError::FrameWidth { line: i + 1, expected: width, found: values });
        }
        found += 1;
    }
    if found != frames {
        return Err(BvhError::FrameCount { line: lines.len(), declared: frames, found });
    }
    Ok((frames, frame_time_s, motion))
}
