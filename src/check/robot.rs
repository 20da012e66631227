//! Robot skills (`robot skill ...`): the rules that keep a robot skill
//! runnable outside fsac, where the robot implements it.
//!
//! A robot skill's body is only the simulation of the robot's code; under
//! `fsac serve` and in exports the robot runs it and is sent the state's
//! parameter values in units and the slots the skill reads. So its
//! parameters must be plain values (no network: a network is computation
//! fsac runs, `E0340`), and it must have a body to simulate it (`E0341`).
//! Everything else a body may do (world fields, its declared slots,
//! functions, constants, random draws, models standing in for the robot's
//! own classifiers) is as for any skill; slot declarations are checked by
//! the slot rules (`E0303`, `E0304`).

use super::resolve::Checker;
use crate::diag::{Code, Diagnostic};
use crate::fsa::ParamKind;
use crate::syntax::ast;

impl<'f> Checker<'f> {
    pub(super) fn check_robot_skills(&mut self) {
        for (r, item) in self.all_items() {
            let ast::Item::Skill(s) = item else { continue };
            if !s.robot {
                continue;
            }
            if s.body.is_none() {
                let d = Diagnostic::new(
                    Code::RobotSkillWithoutBody,
                    format!("robot skill `{}` has no body", s.name.name),
                )
                .at(s.name.span, "declared without a body")
                .with_help(
                    "give it a body that simulates what the robot does, for evolution to run",
                );
                self.report(d);
            }
            let nets: Vec<(String, crate::source::Span)> = self
                .skills
                .get(&r)
                .map(|sig| {
                    sig.params
                        .iter()
                        .filter(|p| matches!(p.kind, Some(ParamKind::Ctrnn { .. })))
                        .map(|p| (p.name.clone(), p.span))
                        .collect()
                })
                .unwrap_or_default();
            for (name, span) in nets {
                let d = Diagnostic::new(
                    Code::RobotSkillNetwork,
                    format!(
                        "robot skill `{}` has a network parameter `{name}`",
                        s.name.name
                    ),
                )
                .at(span, "a network, which fsac runs, not the robot")
                .with_help(
                    "put the network in a skill without `robot` that writes a slot, and let the robot skill read that slot",
                );
                self.report(d);
            }
        }
    }
}
