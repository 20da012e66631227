//! `evolve` items: the world, skills and reward of a search, and its settings
//! checked against `settings::SETTINGS` and applied over the defaults.

use super::limits::MAX_NESTING;
use super::resolve::Checker;
use super::suggest;
use super::CheckedEvolve;
use crate::diag::{Code, Diagnostic};
use crate::fsa::SkillId;
use crate::settings::{check_value, setting_info, SettingKind, SettingValue, Settings, SETTINGS};
use crate::syntax::ast::{self, ExprKind};
use std::collections::HashMap;

/// The keys the checker handles itself, before the table's.
const ITEM_KEYS: [&str; 5] = ["world", "skills", "reward", "success", "satisfies"];

impl Checker<'_> {
    /// Checks the `evolve` items of every file (so that what they use counts
    /// as used) and returns those of the entry file.
    pub(super) fn check_evolves(
        &mut self,
        index: &HashMap<super::ItemRef, SkillId>,
        table: &super::SkillTable,
    ) -> Vec<CheckedEvolve> {
        let mut out = Vec::new();
        for (r, item) in self.all_items() {
            if let ast::Item::Evolve(e) = item {
                let mut checked = self.check_evolve(r.file, e, index);
                self.check_generation(e, &checked, table);
                self.check_exits(e, &checked, table);
                // Another file's item sees only the skills the entry file's
                // table holds: its `success` is checked with its own file.
                if r.file == 0 {
                    checked.success = self.evolve_success(e, &checked, table);
                }
                if r.file == 0 {
                    out.push(checked);
                }
            }
        }
        out
    }

    fn check_evolve(
        &mut self,
        file: usize,
        e: &ast::EvolveItem,
        index: &HashMap<super::ItemRef, SkillId>,
    ) -> CheckedEvolve {
        let mut res = CheckedEvolve {
            name: e.name.name.clone(),
            world: None,
            skills: Vec::new(),
            reward: None,
            success: Vec::new(),
            settings: Settings::default(),
            given: Vec::new(),
            satisfies: Vec::new(),
            properties: Vec::new(),
            span: e.span,
        };
        let mut seen: HashMap<&str, &ast::Setting> = HashMap::new();
        for s in &e.settings {
            let key = s.key.name.as_str();
            if let Some(prev) = seen.get(key) {
                let d = Diagnostic::new(
                    Code::DuplicateSetting,
                    format!("setting `{key}` is given twice"),
                )
                .at(s.key.span, "given again here")
                .with_label(prev.key.span, "first given here")
                .with_help("keep one of them");
                self.report(d);
                continue;
            }
            seen.insert(key, s);
            match key {
                "world" | "reward" => {
                    let Some(name) = self.single_name(s) else {
                        continue;
                    };
                    if key == "world" {
                        if let Some(r) = self
                            .expect_item(file, name, "world", |i| matches!(i, ast::Item::World(_)))
                        {
                            res.world = Some(name.name.clone());
                            if file == 0 && self.program_world.is_some_and(|p| p != r) {
                                let d = Diagnostic::new(Code::WorldMismatch, format!("this search runs on world `{}`, but the program runs on another", name.name))
                                    .at(name.span, "a second world")
                                    .with_help("search every `evolve` item of a file in the same world");
                                self.report(d);
                            }
                        }
                    } else if let Some(r) =
                        self.expect_item(file, name, "reward", super::automata::scores)
                    {
                        res.reward = self.reward_ids.get(&r).copied();
                    }
                }
                // Names of exits, checked once the skills are known (`evolve_success`).
                "success" => {}
                // Resolved and translated by the properties pass (`props.rs`).
                "satisfies" => {
                    for v in &s.values {
                        match &v.kind {
                            ExprKind::Name(n) => res.satisfies.push(n.clone()),
                            _ => {
                                let d = Diagnostic::new(
                                    Code::SettingKindMismatch,
                                    "`satisfies` lists property names",
                                )
                                .at(v.span, "not a property name");
                                self.report(d);
                            }
                        }
                    }
                }
                "skills" => {
                    for v in &s.values {
                        let ExprKind::Name(n) = &v.kind else {
                            let d = Diagnostic::new(
                                Code::SettingKindMismatch,
                                "`skills` lists skill names",
                            )
                            .at(v.span, "not a skill name");
                            self.report(d);
                            continue;
                        };
                        let want =
                            |i: &ast::Item| matches!(i, ast::Item::Skill(_) | ast::Item::Fsa(_));
                        let Some(r) = self.expect_item(file, n, "skill", want) else {
                            continue;
                        };
                        match index.get(&r) {
                            Some(id) if res.skills.contains(id) => {
                                let d = Diagnostic::new(
                                    Code::DuplicateSetting,
                                    format!("skill `{}` is listed twice", n.name),
                                )
                                .at(n.span, "listed again here");
                                self.report(d);
                            }
                            Some(id) => {
                                // The evolved automaton runs this one a level below itself.
                                if self.fsa_depths.get(&r) == Some(&MAX_NESTING) {
                                    let d = Diagnostic::new(
                                        Code::AutomataTooDeep,
                                        format!(
                                            "automaton `{}` runs automata {MAX_NESTING} deep; an automaton evolved from it would nest {} deep",
                                            n.name,
                                            MAX_NESTING + 1
                                        ),
                                    )
                                    .at(n.span, "used as a skill of the search")
                                    .with_help(format!(
                                        "automata may nest at most {MAX_NESTING} deep: search with an automaton one level shallower"
                                    ));
                                    self.report(d);
                                }
                                res.skills.push(*id)
                            }
                            None => {}
                        }
                    }
                }
                _ => {
                    if let Some(v) = self.setting_value(s) {
                        // `setting_value` checked it against the table, so it fits.
                        if res.settings.set(key, &v).is_ok() {
                            res.given.push(key.to_string());
                        }
                    }
                }
            }
        }
        // Without a `world` setting the search runs on the program's world (or none).
        if res.world.is_none() && !seen.contains_key("world") {
            res.world = self
                .program_world
                .and_then(|r| self.worlds.get(&r))
                .map(|w| w.name.clone());
        }
        if !seen.contains_key("skills") {
            self.missing(e, "skills", "skills: NeuralNetwork, RobotMove");
        }
        if !seen.contains_key("reward") {
            self.missing(e, "reward", "reward: found");
        }
        res
    }

    /// The `success:` setting of `e`: exits of the search's skills.
    fn evolve_success(
        &mut self,
        e: &ast::EvolveItem,
        checked: &CheckedEvolve,
        table: &super::SkillTable,
    ) -> Vec<String> {
        let Some(s) = e.settings.iter().find(|s| s.key.name == "success") else {
            return Vec::new();
        };
        let mut names = Vec::new();
        for v in &s.values {
            match &v.kind {
                ExprKind::Name(n) => names.push(n.clone()),
                _ => {
                    let d =
                        Diagnostic::new(Code::SettingKindMismatch, "`success` lists exit names")
                            .at(v.span, "not an exit name")
                            .with_help("write the exits that count as success: `success: done`");
                    self.report(d);
                }
            }
        }
        let mut exits: Vec<&str> = Vec::new();
        for id in &checked.skills {
            for x in table
                .skills
                .get(id.0 as usize)
                .map_or(&[][..], |r| &r.exits[..])
            {
                if !exits.contains(&x.as_str()) {
                    exits.push(x);
                }
            }
        }
        self.success_exits(&names, &exits, "the exits of the search's skills")
    }

    /// Refuses a search whose first generation would not fit in memory
    /// (`limits::generation_too_large`), at `population` or `initial_states`
    /// (whichever is given; both are labelled), else at the item's name.
    fn check_generation(
        &mut self,
        e: &ast::EvolveItem,
        c: &CheckedEvolve,
        table: &super::SkillTable,
    ) {
        let genes = c
            .skills
            .iter()
            .filter_map(|id| table.skills.get(id.0 as usize))
            .map(|row| row.genes)
            .max()
            .unwrap_or(0);
        let (population, states) = (c.settings.population, c.settings.initial_states);
        let Some(why) = super::limits::generation_too_large(population, states, genes) else {
            return;
        };
        let span_of = |key: &str| {
            e.settings
                .iter()
                .find(|s| s.key.name == key)
                .map(|s| s.span)
        };
        let mut d = Diagnostic::new(Code::GenerationTooLarge, why);
        let mut labelled = false;
        for (key, value) in [("population", population), ("initial_states", states)] {
            if let Some(span) = span_of(key) {
                let text = format!(
                    "{value} {}",
                    if key == "population" {
                        "automata"
                    } else {
                        "states each"
                    }
                );
                d = if labelled {
                    d.with_label(span, text)
                } else {
                    d.at(span, text)
                };
                labelled = true;
            }
        }
        if !labelled {
            d = d.at(e.name.span, "with the default sizes");
        }
        d = d.with_help(format!(
            "make `population` or `initial_states` smaller (population × initial_states × ({} + 8 × genes) at most {} bytes)",
            super::limits::STATE_BYTES,
            super::limits::MAX_GENERATION_BYTES
        ));
        self.report(d);
    }

    /// The evolved automaton's exits are its skills' `exit` outcomes: with
    /// none, no automaton can end (and none can be written, `fsa E -> {`).
    /// Reported at the item, before a search runs.
    fn check_exits(&mut self, e: &ast::EvolveItem, c: &CheckedEvolve, table: &super::SkillTable) {
        let rows: Vec<_> = c
            .skills
            .iter()
            .filter_map(|id| table.skills.get(id.0 as usize))
            .collect();
        // A listed skill that did not resolve was reported: it may have had one.
        let listed = e
            .settings
            .iter()
            .find(|s| s.key.name == "skills")
            .map_or(0, |s| s.values.len());
        if rows.is_empty() || rows.len() != listed || rows.iter().any(|row| !row.exits.is_empty()) {
            return;
        }
        let names: Vec<String> = rows.iter().map(|r| format!("`{}`", r.name)).collect();
        let mut d = Diagnostic::new(
            Code::EvolveWithoutExit,
            format!(
                "`evolve {}` searches skills of which none has an `exit` outcome, so no automaton of them can end",
                e.name.name
            ),
        )
        .at(e.name.span, "no skill of this search can end its automaton");
        if let Some(s) = e.settings.iter().find(|s| s.key.name == "skills") {
            d = d.with_label(s.span, format!("{}: no `exit` outcome", names.join(", ")));
        }
        d = d.with_help(
            "give some skill an `exit` outcome (`skill Dock -> exit done | failure { ... }`), or add a skill that has one to `skills`",
        );
        self.report(d);
    }

    fn missing(&mut self, e: &ast::EvolveItem, key: &str, example: &str) {
        let d = Diagnostic::new(
            Code::MissingSetting,
            format!("`evolve {}` does not say which {key} to use", e.name.name),
        )
        .at(e.name.span, format!("no `{key}` setting"))
        .with_help(format!("add a line such as `{example}`"));
        self.report(d);
    }

    fn single_name<'a>(&mut self, s: &'a ast::Setting) -> Option<&'a ast::Ident> {
        match s.values.as_slice() {
            [v] => match &v.kind {
                ExprKind::Name(n) => Some(n),
                _ => {
                    let d = Diagnostic::new(
                        Code::SettingKindMismatch,
                        format!("`{}` takes a name", s.key.name),
                    )
                    .at(v.span, "not a name");
                    self.report(d);
                    None
                }
            },
            _ => {
                let d = Diagnostic::new(
                    Code::SettingKindMismatch,
                    format!("`{}` takes one value, found {}", s.key.name, s.values.len()),
                )
                .at(s.span, "expected one name");
                self.report(d);
                None
            }
        }
    }

    fn setting_value(&mut self, s: &ast::Setting) -> Option<SettingValue> {
        let key = s.key.name.as_str();
        let Some(info) = setting_info(key) else {
            let candidates = ITEM_KEYS
                .iter()
                .copied()
                .chain(SETTINGS.iter().map(|s| s.key));
            let mut d = Diagnostic::new(Code::UnknownSetting, format!("unknown setting `{key}`"))
                .at(s.key.span, "not a setting");
            d = match suggest::did_you_mean(key, candidates) {
                Some(h) => d.with_help(h),
                None => d.with_note(
                    "`fsac evolve --list-settings` lists the settings (docs/settings.md)",
                ),
            };
            self.report(d);
            return None;
        };
        let [v] = s.values.as_slice() else {
            let d = Diagnostic::new(
                Code::SettingKindMismatch,
                format!("`{key}` takes one value, found {}", s.values.len()),
            )
            .at(s.span, "expected one value");
            self.report(d);
            return None;
        };
        let mismatch = |this: &mut Self, want: &str| {
            let d = Diagnostic::new(Code::SettingKindMismatch, format!("`{key}` takes {want}"))
                .at(v.span, format!("expected {want}"))
                .with_help(format!("the default is `{key}: {}`", info.default));
            this.report(d);
            None
        };
        let value = match info.kind {
            SettingKind::Int { .. } => match super::signed_number(v) {
                // A whole number too large for an `i64` is out of bounds, not of the wrong kind.
                Some((text, x)) if !text.contains(['.', 'e', 'E']) => {
                    SettingValue::Int(text.parse::<i64>().unwrap_or(if x < 0.0 {
                        i64::MIN
                    } else {
                        i64::MAX
                    }))
                }
                _ => return mismatch(self, "a whole number"),
            },
            SettingKind::Real { .. } => match super::signed_number(v) {
                Some((_, x)) => SettingValue::Real(x),
                None => return mismatch(self, "a number"),
            },
            SettingKind::Bool => match v.kind {
                ExprKind::Bool(b) => SettingValue::Bool(b),
                _ => return mismatch(self, "`true` or `false`"),
            },
            SettingKind::Choice(choices) => {
                let list = choices
                    .iter()
                    .map(|c| format!("`{c}`"))
                    .collect::<Vec<_>>()
                    .join(" or ");
                match &v.kind {
                    ExprKind::Name(n) if choices.contains(&n.name.as_str()) => {
                        SettingValue::Choice(n.name.clone())
                    }
                    ExprKind::Name(n) => {
                        let mut d = Diagnostic::new(
                            Code::SettingKindMismatch,
                            format!("`{key}` is {list}, found `{}`", n.name),
                        )
                        .at(n.span, "not a choice");
                        if let Some(h) = suggest::did_you_mean(&n.name, choices.iter().copied()) {
                            d = d.with_help(h);
                        }
                        self.report(d);
                        return None;
                    }
                    _ => return mismatch(self, &list),
                }
            }
        };
        // The bounds are the settings table's own check.
        if let Err(why) = check_value(info.kind, &value) {
            let d = Diagnostic::new(
                Code::SettingOutOfBounds,
                format!("`{key}` is out of bounds: {why}"),
            )
            .at(v.span, "out of bounds")
            .with_help(format!("the default is `{key}: {}`", info.default));
            self.report(d);
            return None;
        }
        Some(value)
    }
}
