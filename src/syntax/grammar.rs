//! The pest parser derived from `grammar/fsa.pest`, and pest errors turned into diagnostics.
//!
//! Nothing outside the syntax layer sees a pest type: `lower.rs` consumes the
//! pairs, and [`syntax_error`] turns a pest error into one `E0001` (or
//! `E0002` when pest's own stack or call guard stopped the parse).

use crate::diag::{Code, Diagnostic};
use crate::source::{SourceId, Span};
use pest::error::{ErrorVariant, InputLocation};
use pest::Parser as _;
use pest_derive::Parser;
use std::sync::Mutex;

#[derive(Parser)]
#[grammar = "grammar/fsa.pest"]
pub(crate) struct FsaParser;

/// What the user should read for a rule pest says it expected.
fn rule_name(rule: Rule) -> Option<&'static str> {
    Some(match rule {
        Rule::EOI => "end of file",
        Rule::ident | Rule::word | Rule::name => "a name",
        Rule::number | Rule::signed_number => "a number",
        Rule::integer => "an integer",
        Rule::string | Rule::string_body => "a string",
        Rule::kw_use
        | Rule::kw_project
        | Rule::project_item
        | Rule::use_item
        | Rule::const_item
        | Rule::type_item
        | Rule::kw_enum
        | Rule::enum_item
        | Rule::fn_item
        | Rule::world_item
        | Rule::slot_item
        | Rule::skill_item
        | Rule::model_item
        | Rule::reward_item
        | Rule::evolve_item
        | Rule::fsa_item => ITEM,
        Rule::kw_const => "`const`",
        Rule::kw_type => "`type`",
        Rule::kw_fn => "`fn`",
        Rule::kw_world => "`world`",
        Rule::kw_slot => "`slot`",
        Rule::kw_skill => "`skill`",
        Rule::kw_robot => "`robot`",
        Rule::kw_model => "`model`",
        Rule::kw_reward | Rule::fsa_reward => "`reward`",
        Rule::kw_evolve => "`evolve`",
        Rule::kw_fsa => "`fsa`",
        Rule::kw_let | Rule::let_stmt => "`let`",
        Rule::kw_else | Rule::else_if => "`else`",
        Rule::kw_if | Rule::if_expr => "`if`",
        Rule::kw_return | Rule::return_stmt => "`return`",
        Rule::kw_reject | Rule::reject_member => "`reject if`",
        Rule::kw_reads | Rule::reads_clause => "`reads`",
        Rule::kw_writes | Rule::writes_clause => "`writes`",
        Rule::kw_exit | Rule::exit_target => "`exit`",
        Rule::kw_start | Rule::start_decl => "`start`",
        Rule::kw_state | Rule::state_decl => "`state`",
        Rule::kw_limit | Rule::limit_decl => "`limit`",
        Rule::kw_in => "`in`",
        Rule::kw_real => "`real`",
        Rule::kw_int => "`int`",
        Rule::kw_bool => "`bool`",
        Rule::kw_for | Rule::for_stmt => "`for`",
        Rule::kw_break | Rule::break_stmt => "`break`",
        Rule::kw_continue | Rule::continue_stmt => "`continue`",
        Rule::range_dots => "`..`",
        Rule::array_len => "`[`",
        Rule::fill_count => "`;`",
        Rule::arrow => "`->`",
        Rule::assign_eq => "`=`",
        Rule::use_path => "a module path",
        Rule::module_word => "a module name",
        Rule::use_names => "`{`",
        Rule::field_decl => "a field (`name: type`)",
        Rule::type_expr => "a type",
        Rule::world_field => "a world field (`name: type = value`)",
        Rule::skill_params => "`(`",
        Rule::skill_param => "a parameter (`name: real in lo..hi`)",
        Rule::real_param
        | Rule::vector_param
        | Rule::int_param
        | Rule::bool_param
        | Rule::named_param
        | Rule::kind_param => "a parameter type",
        Rule::kind_arg => "a kind argument (`name: value`)",
        Rule::range => "a range (`lo..hi`)",
        Rule::outcome_decl => "an outcome",
        Rule::setting => "a setting (`key: value`)",
        Rule::state_args => "`(`",
        Rule::state_arg => "a parameter value (`name: 0.5`, `name: [0.5, ...]`)",
        Rule::gene_list => "a list of values (`[0.5, ...]`)",
        Rule::variant_value => "a variant name",
        Rule::transition => "a transition (`outcome -> Target`)",
        Rule::block => "a block (`{ ... }`)",
        Rule::expr_stmt => "a statement",
        Rule::expr
        | Rule::binary
        | Rule::unary
        | Rule::postfix
        | Rule::paren
        | Rule::vector
        | Rule::call
        | Rule::cast_name => "an expression",
        Rule::binary_op => "an operator",
        Rule::prefix_op => "an expression",
        Rule::member => "`.`",
        Rule::index => "`[`",
        Rule::call_args => "`(`",
        Rule::arg => "an argument",
        Rule::bool_lit => "`true` or `false`",
        _ => return None,
    })
}

/// Describes what stands at `pos`: the word, number, operator, or the end of the file.
fn found_at(text: &str, pos: usize) -> (String, usize) {
    let rest = text.get(pos..).unwrap_or("");
    let Some(first) = rest.chars().next() else {
        return ("end of file".to_string(), 0);
    };
    let is_word = |c: char| c.is_ascii_alphanumeric() || c == '_';
    if first.is_ascii_alphabetic() || first == '_' || first.is_ascii_digit() {
        let len = rest.find(|c: char| !is_word(c)).unwrap_or(rest.len());
        let word = &rest[..len];
        let what = if is_keyword(word) {
            format!("keyword `{word}`")
        } else {
            format!("`{word}`")
        };
        return (what, len);
    }
    if first == '\n' || first == '\r' {
        return ("end of line".to_string(), 0);
    }
    if first == '"' {
        return ("a string".to_string(), 1);
    }
    for op in ["->", "..", "==", "!=", "<=", ">=", "&&", "||", "??", "//"] {
        if rest.starts_with(op) {
            let what = if op == "//" {
                "a comment".to_string()
            } else {
                format!("`{op}`")
            };
            return (what, op.len());
        }
    }
    (format!("`{first}`"), first.len_utf8())
}

pub(crate) fn is_keyword(word: &str) -> bool {
    matches!(
        word,
        "use"
            | "const"
            | "type"
            | "fn"
            | "world"
            | "slot"
            | "skill"
            | "model"
            | "reward"
            | "evolve"
            | "fsa"
            | "let"
            | "else"
            | "if"
            | "return"
            | "reject"
            | "reads"
            | "writes"
            | "exit"
            | "start"
            | "state"
            | "limit"
            | "in"
            | "true"
            | "false"
            | "real"
            | "int"
            | "bool"
            | "for"
            | "break"
            | "continue"
    )
}

/// "a", "a or b", "a, b or c".
fn one_of(items: &[&str]) -> String {
    match items {
        [] => "something else".to_string(),
        [one] => one.to_string(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

/// Parses `text` again with pest's error detail on, and explains the failure.
///
/// The detail (every token tried at the furthest position) costs about as much
/// as the parse itself, so it is collected only once a parse has failed. The
/// switch is process-wide: the lock keeps concurrent re-parses from turning it
/// off under each other, so the message never depends on timing.
pub(crate) fn explain_failure(
    source: SourceId,
    text: &str,
    unclosed: &[usize],
    unclosed_string: Option<usize>,
) -> Diagnostic {
    static DETAIL: Mutex<()> = Mutex::new(());
    let result = {
        let _guard = DETAIL
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        pest::set_error_detail(true);
        let result = FsaParser::parse(Rule::file, text);
        pest::set_error_detail(false);
        result
    };
    match result {
        Ok(_) => Diagnostic::new(Code::SyntaxError, "the text does not follow the grammar")
            .at(Span::new(source, 0, 0), ""),
        Err(e) => syntax_error(source, text, &e, unclosed, unclosed_string),
    }
}

/// Tokens and rules that continue an expression: useful only when nothing else is expected.
const CONTINUATIONS: &[&str] = &["an operator", "`.`", "`[`", "`(`", "`;`"];

/// The one diagnostic for a failed pest parse.
fn syntax_error(
    source: SourceId,
    text: &str,
    error: &pest::error::Error<Rule>,
    unclosed: &[usize],
    unclosed_string: Option<usize>,
) -> Diagnostic {
    let classic = match error.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((s, _)) => s,
    };
    let mut expected: Vec<&str> = Vec::new();
    let push = |name: &'static str, expected: &mut Vec<&str>| {
        if !expected.contains(&name) {
            expected.push(name);
        }
    };
    let positives = match &error.variant {
        ErrorVariant::ParsingError { positives, .. } => positives.clone(),
        ErrorVariant::CustomError { message } => {
            // pest's own guards: the input is nested too deeply for the parser.
            let span = Span::new(source, classic, classic);
            return Diagnostic::new(
                Code::NestingTooDeep,
                "the text is nested too deeply to parse",
            )
            .at(span, message.clone())
            .with_help("split the expression with `let` statements or helper functions");
        }
    };
    let attempts = error.parse_attempts();
    let mut pos = attempts
        .as_ref()
        .map_or(classic, |a| a.max_position.max(classic));
    // A keyword where a name belongs: pest's furthest attempt is the keyword's
    // own end check, one token too far; the rule that failed is at the keyword.
    let at_classic = skip_gap(text, classic);
    let (_, classic_len) = found_at(text, at_classic);
    if pos > classic && pos <= at_classic + classic_len {
        pos = classic;
    }
    if pos == classic {
        for name in positives.iter().filter_map(|r| rule_name(*r)) {
            push(name, &mut expected);
        }
    }
    if let Some(a) = &attempts {
        if a.max_position == pos {
            for t in a.expected_tokens() {
                if let Some(name) = token_name(&t.to_string()) {
                    push(name, &mut expected);
                }
            }
        }
    }
    // One entry per idea: "an item" covers the item keywords, "an expression" what starts one.
    if expected.contains(&ITEM) {
        expected.retain(|e| *e == ITEM || !ITEM_KEYWORDS.contains(e));
    }
    if expected.contains(&"an expression") {
        expected.retain(|e| !EXPR_STARTS.contains(e));
    }
    if expected.iter().any(|e| !CONTINUATIONS.contains(e)) {
        expected.retain(|e| !CONTINUATIONS.contains(e));
    }
    // Right after a word or number, pest also tried to make it longer; that is no advice.
    let glued = pos > 0
        && text
            .as_bytes()
            .get(pos - 1)
            .is_some_and(|b| b.is_ascii_alphanumeric() || *b == b'_');
    if glued && expected.iter().any(|e| *e != "a name" && *e != "a number") {
        expected.retain(|e| *e != "a name" && *e != "a number");
    }
    if let Some(i) = expected.iter().position(|e| *e == "end of file") {
        let eof = expected.remove(i);
        expected.push(eof);
    }
    // The whitespace before the failing token is never the culprit: point at the
    // token, or just after the last token when the file ends.
    let mut pos = skip_gap(text, pos);
    let (found, len) = found_at(text, pos);
    if pos >= text.len() {
        pos = text.trim_end().len();
    }
    let span = Span::new(source, pos, pos + len);
    let word = text.get(pos..pos + len).unwrap_or("");
    if let Some(start) = unclosed_string.filter(|&s| s <= pos) {
        return Diagnostic::new(Code::SyntaxError, "this string is never closed")
            .at(
                Span::new(source, start, start + 1),
                "the string starts here",
            )
            .with_help("end the string with `\"` on the same line; strings cannot span lines");
    }
    let list = one_of(&expected);
    let mut diag = Diagnostic::new(Code::SyntaxError, format!("expected {list}, found {found}"))
        .at(span, format!("expected {list}"));
    let expects = |s: &str| expected.contains(&s);
    if expects("`->`") && (word.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')) {
        diag = diag.with_help(format!("write `->` before `{word}`"));
    } else if expects("a name") && is_keyword(word) {
        diag = diag.with_help(format!(
            "`{word}` is a keyword and cannot be used as a name; choose another name"
        ));
    } else if word.starts_with('.') && text[pos + 1..].starts_with(|c: char| c.is_ascii_digit()) {
        diag = diag.with_help("numbers start with a digit: write `0.5`, not `.5`");
    } else if text[..pos].ends_with('.')
        && text[..pos.saturating_sub(1)].ends_with(|c: char| c.is_ascii_digit())
    {
        diag = diag.with_help("a number needs a digit after its point: write `1.0`, not `1.`");
    } else if expects("`start`") {
        diag = diag.with_help("an `fsa` names its first state first: `start STATE`");
    } else if expects("`.`")
        && expected.len() == 1
        && text[..pos]
            .trim_end()
            .ends_with(|c: char| c.is_ascii_alphanumeric())
    {
        diag = diag.with_help("`use` names a module and an item: `use pr2.world.Room` or `use std.geometry.{Pose, sees}`");
    } else if found == "end of file" {
        if let Some(&open) = unclosed.last() {
            let bracket = &text[open..open + 1];
            let close = match bracket {
                "(" => ")",
                "[" => "]",
                _ => "}",
            };
            diag = diag
                .with_label(
                    Span::new(source, open, open + 1),
                    format!("this `{bracket}` is never closed"),
                )
                .with_help(format!("add the missing `{close}`"));
        }
    } else if word == ":" && expected == ["`=`"] {
        diag = diag.with_help("`let`, `model` and `reward` take no type: write `let x = 1`");
    } else if word == "else" {
        diag =
            diag.with_help("`else` follows the `}` that closes an `if` block; is a `}` missing?");
    } else if expects("`:`") && word == "=" {
        diag = diag.with_help("write the type after the name, as in `x: real = 1`");
    } else if expects("`:`") && word.starts_with(|c: char| c.is_ascii_alphabetic()) {
        diag = diag.with_help("write `:` between a name and its type, as in `x: real`");
    }
    diag
}

const ITEM: &str = "an item";
const ITEM_KEYWORDS: &[&str] = &[
    "`use`", "`const`", "`type`", "`fn`", "`world`", "`slot`", "`skill`", "`model`", "`reward`",
    "`evolve`", "`fsa`",
];
const EXPR_STARTS: &[&str] = &[
    "`!`",
    "`\"`",
    "`(`",
    "`-`",
    "`[`",
    "a name",
    "`exit`",
    "`true`",
    "`false`",
    "`if`",
    "a number",
    "`true` or `false`",
    "`int`",
    "`real`",
];

/// What the user should read for a token pest tried (as pest displays it:
/// the literal, or `a..z` for a character range); `None` for whitespace and comments.
fn token_name(token: &str) -> Option<&'static str> {
    Some(match token {
        " " | "\t" | "\r" | "\n" | "//" => return None,
        "!=" | "%" | "&&" | "*" | "+" | "-" | "/" | "<" | "<=" | "==" | ">" | ">=" | "??"
        | "||" => "an operator",
        "!" => "an expression",
        "_" => "a name",
        "0..9" => "a number",
        t if t.len() == 4 && t.as_bytes()[1..3] == *b".." => "a name",
        t => {
            return KNOWN_TOKENS
                .iter()
                .find(|k| k.trim_matches('`') == t)
                .copied()
        }
    })
}

/// Spellings of the tokens an error can ask for, with their quotes.
const KNOWN_TOKENS: &[&str] = &[
    "`(`", "`)`", "`[`", "`]`", "`{`", "`}`", "`,`", "`:`", "`;`", "`.`", "`..`", "`=`", "`->`",
    "`|`", "`!`", "`-`", "`\"`", "`use`", "`const`", "`type`", "`fn`", "`world`", "`slot`",
    "`skill`", "`model`", "`reward`", "`evolve`", "`fsa`", "`let`", "`else`", "`if`", "`return`",
    "`reject`", "`reads`", "`writes`", "`exit`", "`start`", "`state`", "`limit`", "`in`", "`true`",
    "`false`", "`real`", "`int`", "`bool`",
];

/// Skips whitespace and comments from `pos`.
fn skip_gap(text: &str, mut pos: usize) -> usize {
    let bytes = text.as_bytes();
    while pos < bytes.len() {
        match bytes[pos] {
            b' ' | b'\t' | b'\r' | b'\n' => pos += 1,
            b'/' if bytes.get(pos + 1) == Some(&b'/') => {
                pos = bytes[pos..]
                    .iter()
                    .position(|&c| c == b'\n')
                    .map_or(bytes.len(), |p| pos + p);
            }
            _ => break,
        }
    }
    pos
}
