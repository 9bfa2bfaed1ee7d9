//! Storm's explicit DRN format: read a model with [`parse_drn`] / [`read_drn`], write one with [`write_drn`] /
//! [`to_drn_string`], so that models move between this project and Storm / stormpy.
//!
//! # The format
//! The grammar below is the one of Storm's `DirectEncodingParser` (the reader) and `DirectEncodingExporter`
//! (the writer):
//! ```text
//! // comment lines start with //
//! @type: MDP
//! @value_type: double
//! @parameters
//!
//! @reward_models
//! length risk
//! @nr_states
//! 3
//! @nr_choices
//! 4
//! @model
//! state 0 [0, 0] init A
//!     action 0 [1, 2]
//!         1 : 0.5
//!         2 : 1/2
//!     action up [1, 0]
//!         0 : 1
//! state 1 [0, 0] B goal
//!     action __NOLABEL__ [0, 0]
//!         1 : 1
//! state 2 "a label with spaces" goal
//!     action 0
//!         2 : 1
//! ```
//! - Header: `@type:` (`MDP`, or `DTMC` read as an MDP with one action per state), optional `@value_type:`
//!   (`double` or `rational`), `@parameters` followed by one line that must be empty (parametric models are not
//!   supported), optional `@placeholders` (lines `$name : value`, referenced as `$name` in values),
//!   `@reward_models` followed by one line of whitespace-separated names, `@nr_states` and (optional)
//!   `@nr_choices`, each followed by a line with the number, then `@model`.
//! - `state ID [state rewards] labels...`: ids run `0, 1, 2, ...` in order; the rewards in brackets are
//!   optional and come *before* the labels (Storm rejects the other order, and so does this reader); labels are
//!   whitespace separated, or double-quoted when they contain whitespace.
//! - `action NAME [action rewards]`, then one `TARGET : PROBABILITY` line per successor. Values are decimals
//!   (`0.25`, `1e-3`), rationals (`1/4`, as Storm writes with exact arithmetic) or `$placeholders`.
//! - A bracket holds one value per reward model (all zero when the bracket is omitted). Without a
//!   `@reward_models` line, the first bracket fixes the number of rewards, named `rew0`, `rew1`, ... as Storm
//!   does.
//!
//! # Semantics in this project
//! - The reward models are the named costs. An action's cost is its action reward plus the state reward of
//!   its state (state rewards are folded into every action of the state).
//! - Goal states are those carrying the label [`DrnOptions::goal_label`] (`goal` by default): they absorb, so
//!   their actions (Storm needs at least one per state) are ignored. Initial states are those labelled `init`,
//!   with a uniform initial distribution over them.
//! - Every label becomes a proposition of the model, `init` and the goal label included.
//! - The name after `action` is kept as the action name of the choice.
//!
//! Row sums (tolerance [`crate::ROW_SUM_TOLERANCE`]), negative or non-finite probabilities and rewards, and
//! non-goal states without actions are reported at the line that holds them ([`Error::Drn`]); properties of
//! the whole model (no goal state, no initial state, no goal reachable) name the file ([`Error::InFile`]).
//!
//! # Writing
//! [`write_drn`] writes `@type: MDP` with `@value_type: double`; probabilities and costs use Rust's
//! shortest round-trip formatting, so reading the file back gives bit-identical numbers. Costs are written as
//! action rewards (no state rewards). A goal state gets the label `goal` (added when it does not carry it) and
//! one zero-reward self-loop named `__NOLABEL__` (Storm requires an action per state and gives that name no
//! choice label); initial states get the label `init`. Lossy corners, each documented on [`write_drn`]: a
//! non-uniform initial distribution (DRN only marks initial states), the reserved labels `init` / `goal` on
//! other states, and names that cannot be written as one token.
//!
//! [`write_drn_dtmc`] writes a model with one choice per non-goal state (the chain a policy induces) as
//! `@type: DTMC` in Storm's DTMC layout: no `action` lines, the choice's costs as state rewards in the state
//! line, the transitions directly below it; the reader reads that layout back (every choice named `0`).
//!
//! # Example
//! ```
//! use lcmdp::drn::{parse_drn, to_drn_string, DrnOptions};
//! use lcmdp::{ChoiceId, StateId};
//!
//! let text = "@type: MDP\n@parameters\n\n@reward_models\nrisk\n@nr_states\n2\n@nr_choices\n3\n@model\n\
//!             state 0 init A\n\taction go [0.5]\n\t\t0 : 1/4\n\t\t1 : 3/4\n\
//!             \taction safe [0]\n\t\t1 : 1\n\
//!             state 1 goal\n\taction 0 [0]\n\t\t1 : 1\n";
//! let model = parse_drn(text, "tiny.drn", &DrnOptions::default())?;
//! assert_eq!((model.num_states(), model.num_choices()), (2, 2)); // the goal's self-loop is dropped
//! assert_eq!(model.successors(ChoiceId::new(0)), (&[0u32, 1][..], &[0.25, 0.75][..]));
//! assert_eq!(model.action_name(ChoiceId::new(1)), "safe");
//! assert!(model.is_goal(StateId::new(1)));
//!
//! // Writing and reading back gives the same model.
//! let again = parse_drn(&to_drn_string(&model), "again.drn", &DrnOptions::default())?;
//! assert_eq!(again.successors(ChoiceId::new(0)), model.successors(ChoiceId::new(0)));
//! assert_eq!(again.cost(ChoiceId::new(0), lcmdp::CostId::new(0)), 0.5);
//!
//! // Errors name the file and the line.
//! let bad = text.replace("1 : 3/4", "1 : 0.5");
//! let err = parse_drn(&bad, "tiny.drn", &DrnOptions::default()).unwrap_err().to_string();
//! assert!(err.starts_with("tiny.drn:12: probabilities of action 'go' of state 0 sum to 0.75"), "{err}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::collections::HashMap;
use std::fmt::Write as _;
use std::io;
use std::path::Path;

use crate::{ActionId, Error, InitialError, Labels, Lcmdp, LcmdpParts, PropId, ROW_SUM_TOLERANCE, StateId, SymbolId};

/// The label that marks initial states in DRN files.
pub const INIT_LABEL: &str = "init";

/// The default label of goal states, and the label [`write_drn`] gives them.
pub const DEFAULT_GOAL_LABEL: &str = "goal";

/// The action name Storm uses for a choice without choice label; [`write_drn`] names goal self-loops so.
pub const NO_LABEL_ACTION: &str = "__NOLABEL__";

/// Options for reading DRN files.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DrnOptions {
    /// The label that marks the absorbing goal states. Default: `goal`.
    pub goal_label: String,
}

impl Default for DrnOptions {
    fn default() -> Self {
        DrnOptions { goal_label: DEFAULT_GOAL_LABEL.to_string() }
    }
}

impl DrnOptions {
    /// Options whose goal states are the states labelled `label`.
    pub fn with_goal_label(label: impl Into<String>) -> Self {
        DrnOptions { goal_label: label.into() }
    }
}

/// Reads a model from the text of a DRN file; `file_name` is used in error messages only.
///
/// # Errors
/// [`Error::Drn`] (file, line, what was expected) for a syntax error, an unsupported header, or a malformed
/// state or action (bad row sum, negative or non-finite probability or reward, non-goal state without actions,
/// ids out of order or out of range, `@nr_states` / `@nr_choices` not matching the body); [`Error::InFile`]
/// for a property of the whole model: no initial state, no goal state ([`Error::NoGoalLabel`]), or a goal not
/// reachable from an initial state.
pub fn parse_drn(text: &str, file_name: &str, options: &DrnOptions) -> Result<Lcmdp, Error> {
    Parser::new(file_name, &options.goal_label).run(text)
}

/// The largest DRN file [`read_drn`] reads: 4 GiB. Larger files are refused before reading.
pub const MAX_DRN_BYTES: u64 = 4 << 30;

/// Reads a model from a DRN file (see [`parse_drn`]).
///
/// # Errors
/// [`Error::Io`] if the file cannot be read, is not a regular file (a directory, a device, a fifo) or is
/// larger than [`MAX_DRN_BYTES`] (all refused before reading), [`Error::Drn`] if it is not UTF-8 (naming the line), and every
/// error of [`parse_drn`].
pub fn read_drn(path: &Path, options: &DrnOptions) -> Result<Lcmdp, Error> {
    let file = path.display().to_string();
    let bytes =
        crate::files::read_bounded(path, MAX_DRN_BYTES).map_err(|source| Error::Io { file: file.clone(), source })?;
    let text = match String::from_utf8(bytes) {
        Ok(text) => text,
        Err(e) => {
            let valid = e.utf8_error().valid_up_to();
            let line = 1 + e.as_bytes()[..valid].iter().filter(|&&b| b == b'\n').count();
            return Err(Error::Drn { file, line, msg: "the file is not valid UTF-8 text".into() });
        }
    };
    parse_drn(&text, &file, options)
}

/// Writes `model` in DRN format (see the [module docs](self) for the layout).
///
/// Lossy corners, all documented here:
/// - DRN marks initial states but has no initial distribution: a non-uniform distribution is written as its
///   support (read back as uniform), and a comment in the header says so;
/// - `init` marks initial states and `goal` marks goal states when the file is read back, so those labels
///   are written only on initial / goal states (`goal` is added to goal states that lack it, `init` to
///   initial states);
/// - names are single tokens: whitespace in action and cost names becomes `_`, an empty action name becomes
///   `__NOLABEL__`, empty or repeated cost names get a suffix; labels with whitespace are double-quoted,
///   double quotes inside labels become `'`, and empty labels are skipped.
///
/// # Errors
/// Only the errors of `w`.
pub fn write_drn(model: &Lcmdp, w: &mut impl io::Write) -> io::Result<()> {
    render(model, Kind::Mdp, 1 << 16, &mut |buf: &mut String| {
        w.write_all(buf.as_bytes())?;
        buf.clear();
        Ok(())
    })?;
    w.flush()
}

/// The DRN text of `model` (see [`write_drn`]).
pub fn to_drn_string(model: &Lcmdp) -> String {
    let mut out = String::new();
    // A sink that never fails and keeps everything in one buffer.
    let _ = render(model, Kind::Mdp, usize::MAX, &mut |buf: &mut String| {
        out.push_str(buf);
        buf.clear();
        Ok(())
    });
    out
}

/// Writes `model`, which must have exactly one choice in every non-goal state (a Markov chain, such as the
/// chain a policy induces), as a DRN `@type: DTMC`.
///
/// The layout is Storm's for DTMCs: no `action` lines; each state line carries the costs of the state's one
/// choice as *state rewards* (`state ID [c1, c2, ...] labels...`), and its transitions follow directly below.
/// Goal states get zero rewards and a self-loop (Storm needs a successor per state). Labels, the `init` /
/// `goal` marks, cost names and the lossy corners are those of [`write_drn`]. Read back with [`read_drn`], the
/// model is the same except for the action names: every choice is then named `0`, as Storm names the implicit
/// action of a DTMC state.
///
/// # Errors
/// [`io::ErrorKind::InvalidInput`], before anything is written, if a non-goal state has more than one choice
/// (or none); otherwise only the errors of `w`.
pub fn write_drn_dtmc(model: &Lcmdp, w: &mut impl io::Write) -> io::Result<()> {
    for s in 0..model.num_states() {
        let sid = StateId::new(s);
        let choices = model.choice_range(sid).len();
        if !model.is_goal(sid) && choices != 1 {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "cannot write the model as a DTMC: state {s} has {choices} choices, a DTMC needs exactly one per \
                     non-goal state"
                ),
            ));
        }
    }
    render(model, Kind::Dtmc, 1 << 16, &mut |buf: &mut String| {
        w.write_all(buf.as_bytes())?;
        buf.clear();
        Ok(())
    })?;
    w.flush()
}

// ---------------------------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------------------------

/// Renders the model into a buffer, handing the buffer to `sink` whenever it grows past `flush_at` bytes and
/// once at the end. As [`Kind::Dtmc`], every non-goal state must have exactly one choice (checked by the caller):
/// its costs go into the state line and its transitions follow without an `action` line.
fn render(
    model: &Lcmdp,
    kind: Kind,
    flush_at: usize,
    sink: &mut dyn FnMut(&mut String) -> io::Result<()>,
) -> io::Result<()> {
    let dtmc = kind == Kind::Dtmc;
    let n = model.num_states();
    let k = model.cost_names().len();
    let mut is_initial = vec![false; n];
    for &(s, _) in model.initial() {
        if let Some(flag) = is_initial.get_mut(s.as_usize()) {
            *flag = true;
        }
    }
    let support = model.initial().len();
    let uniform = model.initial().iter().all(|&(_, p)| (p - 1.0 / support as f64).abs() <= 1e-12);
    let num_goals = model.goal_mask().iter().filter(|&&g| g).count();

    let mut buf = String::with_capacity(1 << 12);
    buf.push_str("// Exported by lcmdp (Storm explicit DRN format)\n");
    buf.push_str(if dtmc {
        "// A Markov chain: each state's costs are its state rewards. Goal states carry the label 'goal'; their \
         self-loop is only there because Storm needs a successor.\n"
    } else {
        "// Goal states carry the label 'goal'; their self-loop is only there because Storm needs an action.\n"
    });
    if !uniform {
        buf.push_str(
            "// Note: the initial distribution was not uniform; DRN only marks initial states ('init'), so it reads \
             back as uniform over them.\n",
        );
    }
    buf.push_str(if dtmc { "@type: DTMC\n" } else { "@type: MDP\n" });
    buf.push_str("@value_type: double\n@parameters\n\n@reward_models\n");
    let names = unique_cost_names(model.cost_names());
    buf.push_str(&names.join(" "));
    let _ = write!(buf, "\n@nr_states\n{n}\n@nr_choices\n{}\n@model\n", model.num_choices() + num_goals);

    let labels = model.labels();
    for (s, &initial) in is_initial.iter().enumerate() {
        let sid = StateId::new(s);
        let _ = write!(buf, "state {s}");
        if dtmc {
            // The state rewards: the costs of the state's one choice (zero on goal states).
            let choice = model.choice_range(sid).next().filter(|_| !model.is_goal(sid)).map(crate::ChoiceId::new);
            push_rewards(&mut buf, (0..k).map(|j| choice.map_or(0.0, |c| model.cost(c, crate::CostId::new(j)))));
        }
        for p in labels.state_props(sid) {
            if p != INIT_LABEL && p != DEFAULT_GOAL_LABEL {
                push_label(&mut buf, p);
            }
        }
        if initial {
            push_label(&mut buf, INIT_LABEL);
        }
        if model.is_goal(sid) {
            push_label(&mut buf, DEFAULT_GOAL_LABEL);
            if !dtmc {
                buf.push_str("\n\taction ");
                buf.push_str(NO_LABEL_ACTION);
                push_rewards(&mut buf, (0..k).map(|_| 0.0));
            }
            let _ = writeln!(buf, "\n\t\t{s} : 1");
        } else {
            buf.push('\n');
            for c in model.choice_range(sid) {
                let c = crate::ChoiceId::new(c);
                if !dtmc {
                    buf.push_str("\taction ");
                    push_token(&mut buf, model.action_name(c));
                    push_rewards(&mut buf, (0..k).map(|j| model.cost(c, crate::CostId::new(j))));
                    buf.push('\n');
                }
                let (targets, probs) = model.successors(c);
                for (t, p) in targets.iter().zip(probs) {
                    let _ = writeln!(buf, "\t\t{t} : {p}");
                }
            }
        }
        if buf.len() >= flush_at {
            sink(&mut buf)?;
        }
    }
    sink(&mut buf)
}

/// Cost names as single, distinct, non-empty tokens.
fn unique_cost_names(names: &[String]) -> Vec<String> {
    let mut out: Vec<String> = Vec::with_capacity(names.len());
    for (j, name) in names.iter().enumerate() {
        let mut token: String = name.chars().map(|c| if c.is_whitespace() { '_' } else { c }).collect();
        if token.is_empty() {
            token = format!("rew{j}");
        }
        let base = token.clone();
        let mut suffix = 1;
        while out.contains(&token) {
            token = format!("{base}_{suffix}");
            suffix += 1;
        }
        out.push(token);
    }
    out
}

/// Appends an action name as one token.
fn push_token(buf: &mut String, name: &str) {
    if name.is_empty() {
        buf.push_str(NO_LABEL_ACTION);
    } else {
        buf.extend(name.chars().map(|c| if c.is_whitespace() { '_' } else { c }));
    }
}

/// Appends ` label`, quoted when it holds whitespace or would read as a reward bracket.
fn push_label(buf: &mut String, label: &str) {
    if label.is_empty() {
        return;
    }
    let clean = |c: char| match c {
        '"' => '\'',
        '\n' | '\r' => ' ',
        c => c,
    };
    if label.chars().any(|c| c.is_whitespace() || c == '"') || label.starts_with('[') {
        buf.push_str(" \"");
        buf.extend(label.chars().map(clean));
        buf.push('"');
    } else {
        buf.push(' ');
        buf.push_str(label);
    }
}

/// Appends ` [v1, v2, ...]`, or nothing when there are no reward models.
fn push_rewards(buf: &mut String, values: impl Iterator<Item = f64>) {
    let mut first = true;
    for v in values {
        buf.push_str(if first { " [" } else { ", " });
        let _ = write!(buf, "{v}");
        first = false;
    }
    if !first {
        buf.push(']');
    }
}

// ---------------------------------------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------------------------------------

/// The model types the reader accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Mdp,
    Dtmc,
}

/// The state being read.
#[derive(Debug)]
struct CurState {
    id: u32,
    line: usize,
    goal: bool,
    actions: u32,
}

/// The action being read (its transitions are in `Parser::scratch`).
#[derive(Debug)]
struct CurAction {
    line: usize,
    /// Interned name (`None` for actions of goal states, which are dropped).
    action: Option<ActionId>,
}

/// A line-oriented DRN reader that builds the flat arrays of [`LcmdpParts`] directly.
struct Parser<'o> {
    file: &'o str,
    goal_label: &'o str,
    line: usize,
    kind: Kind,
    nr_states: u32,
    nr_states_line: usize,
    nr_choices: Option<(u64, usize)>,
    cost_names: Vec<String>,
    /// Whether the number of rewards is known (from `@reward_models` or the first bracket).
    costs_known: bool,
    placeholders: HashMap<String, f64>,
    // Model arrays.
    row_groups: Vec<u32>,
    row_ptr: Vec<u32>,
    col_idx: Vec<u32>,
    values: Vec<f64>,
    choice_action: Vec<ActionId>,
    action_names: Vec<String>,
    action_index: HashMap<String, ActionId>,
    cost_cols: Vec<Vec<f64>>,
    props: Vec<String>,
    prop_index: HashMap<String, PropId>,
    symbols: Vec<Vec<PropId>>,
    symbol_index: HashMap<Vec<PropId>, SymbolId>,
    state_symbol: Vec<SymbolId>,
    initial: Vec<u32>,
    goal: Vec<bool>,
    // Reading state.
    state: Option<CurState>,
    action: Option<CurAction>,
    state_rewards: Vec<f64>,
    action_costs: Vec<f64>,
    scratch: Vec<(u32, f64)>,
    scratch_props: Vec<PropId>,
    total_actions: u64,
}

/// Shortens a piece of input for an error message (on a character boundary).
fn shown(s: &str) -> String {
    const MAX: usize = 60;
    if s.chars().count() <= MAX { s.to_string() } else { format!("{}...", s.chars().take(MAX).collect::<String>()) }
}

/// Splits off the first whitespace-separated token of `s` (which has no leading whitespace).
fn first_token(s: &str) -> (&str, &str) {
    match s.find(char::is_whitespace) {
        Some(i) => (&s[..i], s[i..].trim_start()),
        None => (s, ""),
    }
}

/// Parses a number: a decimal (`0.25`, `1e-3`) or a rational (`1/4`). Non-finite values are returned as they
/// are; callers check the range with a message that names what the value is.
fn parse_number(s: &str) -> Option<f64> {
    let s = s.trim();
    if let Some((num, den)) = s.split_once('/') {
        let num: f64 = num.trim().parse().ok()?;
        let den: f64 = den.trim().parse().ok()?;
        if !num.is_finite() || !den.is_finite() || den == 0.0 {
            return None;
        }
        Some(num / den)
    } else {
        s.parse().ok()
    }
}

/// Splits the next label off `rest`: whitespace-separated, or enclosed in double quotes.
fn next_label<'t>(rest: &mut &'t str) -> Result<Option<&'t str>, String> {
    let s = rest.trim_start();
    if s.is_empty() {
        *rest = s;
        return Ok(None);
    }
    if let Some(inner) = s.strip_prefix('"') {
        let Some(end) = inner.find('"') else {
            return Err(format!("unterminated quoted label '{}'", shown(s)));
        };
        let label = &inner[..end];
        let after = &inner[end + 1..];
        if label.is_empty() {
            return Err("empty quoted label '\"\"'".into());
        }
        if after.chars().next().is_some_and(|c| !c.is_whitespace()) {
            return Err(format!("expected whitespace after the quoted label \"{}\"", shown(label)));
        }
        *rest = after;
        return Ok(Some(label));
    }
    let (token, after) = first_token(s);
    if token.starts_with('[') {
        return Err(format!(
            "found '{}' among the labels: rewards come directly after the state id ('state ID [rewards] labels...')",
            shown(token)
        ));
    }
    if token.contains('"') {
        return Err(format!("label '{}' contains a quotation mark (quote the whole label)", shown(token)));
    }
    *rest = after;
    Ok(Some(token))
}

impl<'o> Parser<'o> {
    fn new(file: &'o str, goal_label: &'o str) -> Self {
        Parser {
            file,
            goal_label,
            line: 0,
            kind: Kind::Mdp,
            nr_states: 0,
            nr_states_line: 0,
            nr_choices: None,
            cost_names: Vec::new(),
            costs_known: false,
            placeholders: HashMap::new(),
            row_groups: vec![0],
            row_ptr: vec![0],
            col_idx: Vec::new(),
            values: Vec::new(),
            choice_action: Vec::new(),
            action_names: Vec::new(),
            action_index: HashMap::new(),
            cost_cols: Vec::new(),
            props: Vec::new(),
            prop_index: HashMap::new(),
            symbols: Vec::new(),
            symbol_index: HashMap::new(),
            state_symbol: Vec::new(),
            initial: Vec::new(),
            goal: Vec::new(),
            state: None,
            action: None,
            state_rewards: Vec::new(),
            action_costs: Vec::new(),
            scratch: Vec::new(),
            scratch_props: Vec::new(),
            total_actions: 0,
        }
    }

    /// An error at the current line.
    fn err(&self, msg: impl Into<String>) -> Error {
        self.err_at(self.line, msg)
    }

    /// An error at `line`.
    fn err_at(&self, line: usize, msg: impl Into<String>) -> Error {
        Error::Drn { file: self.file.to_string(), line, msg: msg.into() }
    }

    /// A whole-model error, naming the file.
    fn in_file(&self, source: Error) -> Error {
        Error::InFile { file: self.file.to_string(), source: Box::new(source) }
    }

    fn run(mut self, text: &str) -> Result<Lcmdp, Error> {
        let mut lines = text.split('\n').map(|l| l.strip_suffix('\r').unwrap_or(l)).enumerate().peekable();
        self.parse_header(&mut lines)?;
        // A state needs at least 8 bytes of text: a safe capacity hint that a huge @nr_states cannot inflate.
        let hint = (self.nr_states as usize).min(text.len() / 8);
        self.row_groups.reserve(hint);
        self.goal.reserve(hint);
        self.state_symbol.reserve(hint);
        for (i, raw) in lines {
            self.line = i + 1;
            let line = raw.trim();
            if line.is_empty() || line.starts_with("//") {
                continue;
            }
            let (keyword, rest) = first_token(line);
            match keyword {
                "state" => self.state_line(rest)?,
                "action" => self.action_line(rest)?,
                _ if line.starts_with('@') => {
                    return Err(self.err(format!("unexpected header line '{}' after '@model'", shown(line))));
                }
                _ => self.transition_line(line)?,
            }
        }
        self.finish_state()?;
        self.finish()
    }

    // ---- header ----

    fn parse_header<'t>(
        &mut self,
        lines: &mut std::iter::Peekable<impl Iterator<Item = (usize, &'t str)>>,
    ) -> Result<(), Error> {
        let mut saw_type = false;
        let mut saw_rewards = false;
        let mut saw_params = false;
        let mut saw_value_type = false;
        while let Some((i, raw)) = lines.next() {
            self.line = i + 1;
            let line = raw.trim();
            if line.is_empty() || line.starts_with("//") {
                continue;
            }
            if let Some(t) = line.strip_prefix("@type:") {
                if std::mem::replace(&mut saw_type, true) {
                    return Err(self.err("'@type' declared twice"));
                }
                self.kind = match t.trim() {
                    t if t.eq_ignore_ascii_case("mdp") => Kind::Mdp,
                    t if t.eq_ignore_ascii_case("dtmc") => Kind::Dtmc,
                    t => {
                        return Err(self.err(format!("unsupported model type '{}', expected MDP or DTMC", shown(t))));
                    }
                };
            } else if let Some(v) = line.strip_prefix("@value_type:") {
                if std::mem::replace(&mut saw_value_type, true) {
                    return Err(self.err("'@value_type' declared twice"));
                }
                let v = v.trim();
                if v != "double" && v != "rational" {
                    return Err(self.err(format!("unsupported value type '{}', expected double or rational", shown(v))));
                }
            } else if line == "@parameters" {
                if std::mem::replace(&mut saw_params, true) {
                    return Err(self.err("'@parameters' declared twice"));
                }
                let params = self.header_value(lines, "@parameters", "a line of parameter names (empty)")?;
                if !params.is_empty() {
                    return Err(self.err(format!(
                        "parametric models are not supported (parameters: {}), expected an empty line",
                        shown(params)
                    )));
                }
            } else if line == "@placeholders" {
                self.parse_placeholders(lines)?;
            } else if line == "@reward_models" {
                if std::mem::replace(&mut saw_rewards, true) {
                    return Err(self.err("'@reward_models' declared twice"));
                }
                let names = self.header_value(lines, "@reward_models", "a line of reward model names")?;
                for name in names.split_whitespace() {
                    if self.cost_names.iter().any(|n| n == name) {
                        return Err(self.err(format!("reward model '{}' declared twice", shown(name))));
                    }
                    self.cost_names.push(name.to_string());
                }
                if !self.cost_names.is_empty() {
                    self.set_num_costs(self.cost_names.len());
                }
            } else if line == "@nr_states" {
                if self.nr_states_line != 0 {
                    return Err(self.err("'@nr_states' declared twice"));
                }
                let v = self.header_value(lines, "@nr_states", "the number of states")?;
                self.nr_states_line = self.line;
                self.nr_states = match v.parse::<u64>() {
                    Ok(n) if n >= 1 && n < u64::from(u32::MAX) => n as u32,
                    Ok(0) => return Err(self.err("@nr_states is 0, expected at least one state")),
                    Ok(n) => return Err(self.err(format!("{n} states do not fit in u32 state ids"))),
                    Err(_) => {
                        return Err(self.err(format!("expected the number of states, found '{}'", shown(v))));
                    }
                };
            } else if line == "@nr_choices" {
                if self.nr_choices.is_some() {
                    return Err(self.err("'@nr_choices' declared twice"));
                }
                let v = self.header_value(lines, "@nr_choices", "the number of choices")?;
                match v.parse::<u64>() {
                    Ok(c) => self.nr_choices = Some((c, self.line)),
                    Err(_) => {
                        return Err(self.err(format!("expected the number of choices, found '{}'", shown(v))));
                    }
                }
            } else if line == "@model" {
                if !saw_type {
                    return Err(self.err("'@model' before '@type': the model type must be declared first"));
                }
                if self.nr_states_line == 0 {
                    return Err(self.err("'@model' before '@nr_states': the number of states must be declared first"));
                }
                return Ok(());
            } else {
                return Err(self.err(format!(
                    "unexpected header line '{}', expected @type, @value_type, @parameters, @placeholders, \
                     @reward_models, @nr_states, @nr_choices or @model",
                    shown(line)
                )));
            }
        }
        Err(self.err("the file ends before '@model'"))
    }

    /// The line after a header keyword, trimmed.
    fn header_value<'t>(
        &mut self,
        lines: &mut impl Iterator<Item = (usize, &'t str)>,
        keyword: &str,
        expected: &str,
    ) -> Result<&'t str, Error> {
        let Some((i, raw)) = lines.next() else {
            return Err(self.err(format!("the file ends after '{keyword}', expected {expected}")));
        };
        self.line = i + 1;
        let v = raw.trim();
        if v.starts_with('@') {
            return Err(self.err(format!("expected {expected} after '{keyword}', found '{}'", shown(v))));
        }
        Ok(v)
    }

    /// `$name : value` lines up to the next line that starts with `@`.
    fn parse_placeholders<'t>(
        &mut self,
        lines: &mut std::iter::Peekable<impl Iterator<Item = (usize, &'t str)>>,
    ) -> Result<(), Error> {
        while let Some((i, raw)) = lines.next_if(|(_, l)| !l.trim_start().starts_with('@')) {
            self.line = i + 1;
            let line = raw.trim();
            if line.is_empty() || line.starts_with("//") {
                continue;
            }
            let Some((name, value)) = line.split_once(':') else {
                return Err(self.err(format!("expected '$NAME : VALUE' in '@placeholders', found '{}'", shown(line))));
            };
            let Some(name) = name.trim().strip_prefix('$').filter(|n| !n.is_empty()) else {
                return Err(self.err(format!("placeholder name '{}' must start with '$'", shown(name.trim()))));
            };
            let value = self.value(value, "placeholder value")?;
            if self.placeholders.insert(name.to_string(), value).is_some() {
                return Err(self.err(format!("placeholder '${}' defined twice", shown(name))));
            }
        }
        Ok(())
    }

    /// A value: number, rational or `$placeholder`.
    fn value(&self, s: &str, what: &str) -> Result<f64, Error> {
        let s = s.trim();
        if let Some(name) = s.strip_prefix('$') {
            return self.placeholders.get(name).copied().ok_or_else(|| {
                self.err(format!("unknown placeholder '${}' (not defined in '@placeholders')", shown(name)))
            });
        }
        parse_number(s).ok_or_else(|| {
            self.err(format!(
                "{what} '{}' is not a number (expected a decimal such as 0.25 or a rational such as 1/4)",
                shown(s)
            ))
        })
    }

    /// Fixes the number of rewards (once); earlier choices get zero costs.
    fn set_num_costs(&mut self, k: usize) {
        self.costs_known = true;
        let m = self.choice_action.len();
        self.cost_cols = vec![vec![0.0; m]; k];
        if self.cost_names.is_empty() {
            self.cost_names = (0..k).map(|j| format!("rew{j}")).collect();
        }
        self.state_rewards = vec![0.0; k];
    }

    /// Parses `[v1, v2, ...]` at the start of `rest` (zeros when absent) into the state rewards (`action` is
    /// `None`) or the costs of action `action` of state `sid`, and returns the remainder of the line.
    fn rewards<'t>(&mut self, rest: &'t str, sid: u32, action: Option<&str>) -> Result<&'t str, Error> {
        let out_is_state = action.is_none();
        let Some(inner) = rest.strip_prefix('[') else {
            let k = self.cost_names.len();
            let out = if out_is_state { &mut self.state_rewards } else { &mut self.action_costs };
            out.clear();
            out.resize(k, 0.0);
            return Ok(rest);
        };
        let Some(end) = inner.find(']') else {
            return Err(self.err(format!("missing ']' after the rewards '[{}'", shown(inner))));
        };
        let body = inner[..end].trim();
        let count = if body.is_empty() { 0 } else { body.split(',').count() };
        if !self.costs_known {
            self.set_num_costs(count);
        }
        let k = self.cost_names.len();
        if count != k {
            return Err(self.err(format!(
                "expected {k} reward values (one per reward model: {}), found {count} in '[{}]'",
                self.cost_names.join(", "),
                shown(body)
            )));
        }
        let mut vals = std::mem::take(if out_is_state { &mut self.state_rewards } else { &mut self.action_costs });
        vals.clear();
        for (j, v) in body.split(',').enumerate().take(k) {
            let x = self.value(v, "reward")?;
            if !x.is_finite() || x < 0.0 {
                let owner = match action {
                    None => format!("state {sid}"),
                    Some(a) => format!("action '{}' of state {sid}", shown(a)),
                };
                return Err(self
                    .err(format!("reward '{}' of {owner} is {x}, expected a finite number >= 0", self.cost_names[j])));
            }
            vals.push(x);
        }
        *(if out_is_state { &mut self.state_rewards } else { &mut self.action_costs }) = vals;
        Ok(inner[end + 1..].trim_start())
    }

    // ---- body ----

    fn state_line(&mut self, rest: &str) -> Result<(), Error> {
        self.finish_state()?;
        let (id_str, rest) = first_token(rest);
        let expected = self.goal.len() as u64;
        let id = match id_str.parse::<u64>() {
            Ok(id) => id,
            Err(_) if id_str.is_empty() => return Err(self.err("expected 'state ID', found no state id")),
            Err(_) => return Err(self.err(format!("expected 'state ID', found state id '{}'", shown(id_str)))),
        };
        if id >= u64::from(self.nr_states) {
            return Err(self.err(format!(
                "state {id} is outside the model: @nr_states (line {}) declares {} states",
                self.nr_states_line, self.nr_states
            )));
        }
        if id != expected {
            return Err(
                self.err(format!("state ids must be 0, 1, 2, ... in order: expected state {expected}, found {id}"))
            );
        }
        let id = id as u32;
        let rest = self.rewards(rest, id, None)?;
        // Labels.
        let mut rest = rest;
        let mut is_goal = false;
        let mut is_init = false;
        self.scratch_props.clear();
        while let Some(label) = next_label(&mut rest).map_err(|m| self.err(m))? {
            is_goal |= label == self.goal_label;
            is_init |= label == INIT_LABEL;
            let p = match self.prop_index.get(label) {
                Some(&p) => p,
                None => {
                    let p = PropId::new(self.props.len());
                    self.props.push(label.to_string());
                    self.prop_index.insert(label.to_string(), p);
                    p
                }
            };
            self.scratch_props.push(p);
        }
        self.scratch_props.sort_unstable();
        self.scratch_props.dedup();
        let sym = match self.symbol_index.get(self.scratch_props.as_slice()) {
            Some(&y) => y,
            None => {
                let y = SymbolId::new(self.symbols.len());
                self.symbols.push(self.scratch_props.clone());
                self.symbol_index.insert(self.scratch_props.clone(), y);
                y
            }
        };
        self.state_symbol.push(sym);
        self.goal.push(is_goal);
        if is_init {
            self.initial.push(id);
        }
        self.state = Some(CurState { id, line: self.line, goal: is_goal, actions: 0 });
        Ok(())
    }

    fn action_line(&mut self, rest: &str) -> Result<(), Error> {
        self.finish_action()?;
        let Some(state) = self.state.as_ref() else {
            return Err(self.err("expected 'state ID' before the first 'action'"));
        };
        let (sid, goal, actions) = (state.id, state.goal, state.actions);
        if self.kind == Kind::Dtmc && actions >= 1 {
            return Err(self.err(format!("state {sid} of a DTMC has a second action, expected one action per state")));
        }
        let (name, rest) = first_token(rest);
        if name.is_empty() {
            return Err(self.err("expected 'action NAME [rewards]', found no action name"));
        }
        self.open_action(name, goal)?;
        let rest = self.rewards(rest, sid, Some(name))?;
        if !rest.is_empty() {
            return Err(self.err(format!(
                "unexpected '{}' after action '{}', expected 'action NAME [rewards]'",
                shown(rest),
                shown(name)
            )));
        }
        if !goal {
            // Fold the state rewards into the action's costs.
            for j in 0..self.action_costs.len() {
                let v = self.action_costs[j] + self.state_rewards[j];
                if !v.is_finite() {
                    return Err(self.err(format!(
                        "cost '{}' of action '{}' of state {sid} (action plus state reward) is {v}, expected a finite \
                         number",
                        self.cost_names[j],
                        shown(name)
                    )));
                }
                self.action_costs[j] = v;
            }
        }
        Ok(())
    }

    /// Starts an action of the current state (interning its name unless the state is a goal).
    fn open_action(&mut self, name: &str, goal: bool) -> Result<(), Error> {
        self.total_actions += 1;
        match self.nr_choices {
            Some((declared, line)) if self.total_actions > declared => {
                return Err(self.err(format!("more actions than @nr_choices (line {line}) declares ({declared})")));
            }
            _ => {}
        }
        if let Some(s) = self.state.as_mut() {
            s.actions += 1;
        }
        let action = if goal {
            None
        } else {
            Some(match self.action_index.get(name) {
                Some(&a) => a,
                None => {
                    let a = ActionId::new(self.action_names.len());
                    self.action_names.push(name.to_string());
                    self.action_index.insert(name.to_string(), a);
                    a
                }
            })
        };
        self.scratch.clear();
        self.action = Some(CurAction { line: self.line, action });
        Ok(())
    }

    fn transition_line(&mut self, line: &str) -> Result<(), Error> {
        let Some(state) = self.state.as_ref() else {
            return Err(self.err(format!("expected 'state ID' before transitions, found '{}'", shown(line))));
        };
        let (sid, goal) = (state.id, state.goal);
        if self.action.is_none() {
            if self.kind == Kind::Dtmc && state.actions == 0 {
                // DTMC transitions may follow the state line directly: one implicit action, named as Storm does.
                self.open_action("0", goal)?;
                let k = self.cost_names.len();
                self.action_costs.clear();
                self.action_costs.extend((0..k).map(|j| self.state_rewards[j]));
            } else {
                return Err(self.err(format!("expected 'action NAME' before the transitions of state {sid}")));
            }
        }
        let Some((target, prob)) = line.split_once(':') else {
            return Err(self.err(format!("expected 'TARGET : PROBABILITY', found '{}'", shown(line))));
        };
        let target = target.trim();
        let t = match target.parse::<u64>() {
            Ok(t) => t,
            Err(_) => {
                return Err(self.err(format!(
                    "expected 'TARGET : PROBABILITY' with a state id as target, found '{}'",
                    shown(line)
                )));
            }
        };
        if t >= u64::from(self.nr_states) {
            return Err(self.err(format!(
                "target state {t} is outside the model: @nr_states (line {}) declares {} states",
                self.nr_states_line, self.nr_states
            )));
        }
        let p = self.value(prob, "probability")?;
        if !goal {
            if !p.is_finite() || p < 0.0 {
                return Err(
                    self.err(format!("probability {p} to state {t} of state {sid} is not a finite number >= 0"))
                );
            }
            self.scratch.push((t as u32, p));
        }
        Ok(())
    }

    /// Closes the open action: checks its row sum and appends it to the arrays (goal actions are dropped).
    fn finish_action(&mut self) -> Result<(), Error> {
        let Some(action) = self.action.take() else { return Ok(()) };
        let Some(a) = action.action else { return Ok(()) };
        let sid = self.state.as_ref().map_or(0, |s| s.id);
        let sum = self.scratch.iter().fold(0.0, |acc, &(_, p)| acc + p);
        if (sum - 1.0).abs() > ROW_SUM_TOLERANCE {
            let what = if self.scratch.is_empty() { " (it has no transitions)" } else { "" };
            return Err(self.err_at(
                action.line,
                format!(
                    "probabilities of action '{}' of state {sid} sum to {sum}, expected 1 (tolerance 1e-9){what}",
                    self.action_names[a.as_usize()]
                ),
            ));
        }
        self.scratch.sort_unstable_by_key(|&(t, _)| t);
        let mut last = None;
        for &(t, p) in &self.scratch {
            if last == Some(t) {
                if let Some(v) = self.values.last_mut() {
                    *v += p;
                }
            } else {
                self.col_idx.push(t);
                self.values.push(p);
                last = Some(t);
            }
        }
        let nnz = u32::try_from(self.col_idx.len())
            .map_err(|_| self.err_at(action.line, "too many transitions for u32 indices"))?;
        if self.choice_action.len() >= u32::MAX as usize - 1 {
            return Err(self.err_at(action.line, "too many choices for u32 indices"));
        }
        self.row_ptr.push(nnz);
        self.choice_action.push(a);
        for (col, &v) in self.cost_cols.iter_mut().zip(&self.action_costs) {
            col.push(v);
        }
        Ok(())
    }

    /// Closes the open state: a non-goal state needs an action.
    fn finish_state(&mut self) -> Result<(), Error> {
        self.finish_action()?;
        let Some(state) = self.state.take() else { return Ok(()) };
        if !state.goal && state.actions == 0 {
            return Err(self.err_at(
                state.line,
                format!(
                    "state {} has no action and is not a goal state (no label '{}'); a trajectory would be stuck there",
                    state.id, self.goal_label
                ),
            ));
        }
        self.row_groups.push(self.choice_action.len() as u32);
        Ok(())
    }

    /// Whole-file checks, then the model.
    fn finish(mut self) -> Result<Lcmdp, Error> {
        let n = self.goal.len();
        if n != self.nr_states as usize {
            return Err(self.err_at(
                self.nr_states_line,
                format!("@nr_states declares {} states but the file has {n}", self.nr_states),
            ));
        }
        match self.nr_choices {
            Some((declared, line)) if declared != self.total_actions => {
                return Err(self.err_at(
                    line,
                    format!("@nr_choices declares {declared} choices but the file has {}", self.total_actions),
                ));
            }
            _ => {}
        }
        if self.initial.is_empty() {
            return Err(self.in_file(InitialError::NoLabel { label: INIT_LABEL }.into()));
        }
        if !self.goal.iter().any(|&g| g) {
            return Err(self.in_file(Error::NoGoalLabel { label: self.goal_label.to_string() }));
        }
        let p = 1.0 / self.initial.len() as f64;
        let initial = self.initial.iter().map(|&s| (StateId::from_u32(s), p)).collect();
        let m = self.choice_action.len();
        let mut costs = Vec::with_capacity(m * self.cost_cols.len());
        for col in std::mem::take(&mut self.cost_cols) {
            costs.extend_from_slice(&col);
        }
        let file = self.file;
        let in_file = |e: Error| Error::InFile { file: file.to_string(), source: Box::new(e) };
        let labels = Labels::from_parts(self.props, self.symbols, self.state_symbol).map_err(in_file)?;
        let parts = LcmdpParts {
            row_groups: self.row_groups,
            row_ptr: self.row_ptr,
            col_idx: self.col_idx,
            values: self.values,
            choice_action: self.choice_action,
            action_names: self.action_names,
            costs,
            cost_names: self.cost_names,
            labels: Some(labels),
            initial,
            goal: self.goal,
        };
        Lcmdp::from_parts(parts).map_err(in_file)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_decimal_rational_and_rejects() {
        // Expected values are the decimal / rational read by hand.
        assert_eq!(parse_number("0.25"), Some(0.25));
        assert_eq!(parse_number(" 1/4 "), Some(0.25));
        assert_eq!(parse_number("1e-3"), Some(0.001));
        assert_eq!(parse_number("3 / 4"), Some(0.75));
        assert_eq!(parse_number("1/0"), None);
        assert_eq!(parse_number("1/3/4"), None);
        assert_eq!(parse_number("abc"), None);
        assert_eq!(parse_number(""), None);
        // 1/3 is the correctly rounded quotient, as 1.0 / 3.0 is.
        assert_eq!(parse_number("1/3"), Some(1.0 / 3.0));
    }

    #[test]
    fn labels_plain_quoted_and_errors() {
        let mut rest = "A \"my label\" goal";
        let mut got = Vec::new();
        while let Some(l) = next_label(&mut rest).unwrap() {
            got.push(l);
        }
        assert_eq!(got, ["A", "my label", "goal"]);
        let mut bad = "\"open";
        assert!(next_label(&mut bad).unwrap_err().contains("unterminated quoted label"));
        let mut bad = "init [0]";
        assert_eq!(next_label(&mut bad).unwrap(), Some("init"));
        assert!(next_label(&mut bad).unwrap_err().contains("rewards come directly after the state id"));
        let mut bad = "\"x\"y";
        assert!(next_label(&mut bad).unwrap_err().contains("expected whitespace after the quoted label"));
    }

    #[test]
    fn writer_tokens_and_quotes() {
        let mut buf = String::new();
        push_label(&mut buf, "a b");
        push_label(&mut buf, "[x");
        push_label(&mut buf, "q\"q");
        push_label(&mut buf, "");
        push_label(&mut buf, "plain");
        assert_eq!(buf, " \"a b\" \"[x\" \"q'q\" plain");
        let mut buf = String::new();
        push_token(&mut buf, "go left");
        push_token(&mut buf, "");
        assert_eq!(buf, "go_left__NOLABEL__");
        let names = unique_cost_names(&["a b".into(), String::new(), "a_b".into()]);
        assert_eq!(names, ["a_b", "rew1", "a_b_1"]);
        let mut buf = String::new();
        push_rewards(&mut buf, [0.1, 2.0].into_iter());
        push_rewards(&mut buf, std::iter::empty());
        assert_eq!(buf, " [0.1, 2]");
    }

    /// A chain with one choice per state: 0 (A) -> 1/4 to 0, 3/4 to 1; 1 (B) -> goal 2 or goal 3; the goals
    /// carry labels of their own.
    fn chain() -> Lcmdp {
        let s = StateId::new;
        let mut b = crate::LcmdpBuilder::new(4, &["risk", "length"]);
        b.add_choice(s(0), "go", &[(s(0), 0.25), (s(1), 0.75)], &[0.5, 1.0]);
        b.add_choice(s(1), "on", &[(s(2), 0.1), (s(3), 0.9)], &[2.0, 1.0]);
        b.set_goal(s(2)).set_goal(s(3)).set_initial(&[(s(0), 1.0)]);
        for (x, l) in [(0, "A"), (1, "B"), (2, "C"), (3, "accepting_task")] {
            b.add_label(s(x), l);
        }
        b.build().unwrap()
    }

    #[test]
    fn dtmc_round_trip() {
        let model = chain();
        let mut out = Vec::new();
        write_drn_dtmc(&model, &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        // Storm's DTMC layout: the costs on the state line, transitions directly below, no action lines.
        assert!(text.contains("@type: DTMC\n"), "{text}");
        assert!(!text.lines().any(|l| l.trim_start().starts_with("action")), "{text}");
        assert!(text.contains("state 0 [0.5, 1] A init\n\t\t0 : 0.25\n\t\t1 : 0.75\n"), "{text}");
        assert!(text.contains("state 3 [0, 0] accepting_task goal\n\t\t3 : 1\n"), "{text}");
        assert!(text.contains("@nr_choices\n4\n"), "{text}");

        let back = parse_drn(&text, "chain.drn", &DrnOptions::default()).unwrap();
        assert_eq!((back.num_states(), back.num_choices()), (4, 2));
        assert_eq!(back.cost_names(), model.cost_names());
        assert_eq!(back.goal_mask(), model.goal_mask());
        assert_eq!(back.initial(), model.initial());
        for c in 0..2 {
            let c = crate::ChoiceId::new(c);
            assert_eq!(back.successors(c), model.successors(c));
            assert_eq!(back.state_of(c), model.state_of(c));
            assert_eq!(back.action_name(c), "0");
            for j in 0..2 {
                assert_eq!(back.cost(c, crate::CostId::new(j)), model.cost(c, crate::CostId::new(j)));
            }
        }
        for x in 0..4 {
            let props = |m: &Lcmdp| {
                let mut v: Vec<String> = m.labels().state_props(StateId::new(x)).map(String::from).collect();
                v.retain(|p| p != INIT_LABEL && p != DEFAULT_GOAL_LABEL);
                v.sort();
                v
            };
            assert_eq!(props(&back), props(&model), "state {x}");
        }
        // Writing the chain that was read back gives the same text: the round trip is a fixed point.
        let mut again = Vec::new();
        write_drn_dtmc(&back, &mut again).unwrap();
        assert_eq!(String::from_utf8(again).unwrap(), text);
    }

    #[test]
    fn dtmc_refuses_two_choices_in_a_state() {
        let s = StateId::new;
        let mut b = crate::LcmdpBuilder::new(2, &["risk"]);
        b.add_choice(s(0), "a", &[(s(1), 1.0)], &[1.0]);
        b.add_choice(s(0), "b", &[(s(0), 0.5), (s(1), 0.5)], &[0.0]);
        b.set_goal(s(1)).set_initial(&[(s(0), 1.0)]);
        let model = b.build().unwrap();
        let mut out = Vec::new();
        let err = write_drn_dtmc(&model, &mut out).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        assert!(err.to_string().contains("state 0 has 2 choices"), "{err}");
        assert!(out.is_empty(), "nothing is written before the check");
    }

    #[test]
    fn shown_truncates_on_char_boundaries() {
        let long: String = "é".repeat(100);
        let s = shown(&long);
        assert_eq!(s.chars().count(), 63); // 60 characters and "..."
        assert_eq!(shown("short"), "short");
    }
}
