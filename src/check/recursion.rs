//! Recursive functions: cycles in the call graph, each reported once with
//! its shortest cycle; and chains of calls whose frames together are wider
//! than a run may hold (`limits::MAX_CALL_CHAIN_WIDTH`).

use super::ir;
use super::resolve::Checker;
use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use crate::syntax::ast;
use std::collections::HashMap;

impl<'f> Checker<'f> {
    pub(super) fn check_recursion(&mut self, calls: &[Vec<(ir::FnId, Span)>]) {
        let n = calls.len();
        let mut graph = petgraph::graph::DiGraph::<usize, ()>::new();
        let nodes: Vec<_> = (0..n).map(|i| graph.add_node(i)).collect();
        for (from, cs) in calls.iter().enumerate() {
            for (to, _) in cs {
                graph.update_edge(nodes[from], nodes[to.0 as usize], ());
            }
        }
        let mut sccs = petgraph::algo::tarjan_scc(&graph);
        for scc in &mut sccs {
            scc.sort();
        }
        sccs.sort();
        for scc in sccs {
            let members: Vec<usize> = scc.iter().map(|x| graph[*x]).collect();
            let start = members[0];
            let self_loop = calls[start].iter().any(|(t, _)| t.0 as usize == start);
            if members.len() == 1 && !self_loop {
                continue;
            }
            // Shortest cycle through `start` within the component, by breadth-first search.
            let mut prev: HashMap<usize, usize> = HashMap::new();
            let mut queue = std::collections::VecDeque::from([start]);
            let mut closing = None;
            'search: while let Some(f) = queue.pop_front() {
                for (t, _) in &calls[f] {
                    let t = t.0 as usize;
                    if t == start {
                        closing = Some(f);
                        break 'search;
                    }
                    if members.contains(&t) && !prev.contains_key(&t) {
                        prev.insert(t, f);
                        queue.push_back(t);
                    }
                }
            }
            let mut path = vec![closing.unwrap_or(start)];
            while let Some(&p) = path.last().and_then(|at| prev.get(at)) {
                path.push(p);
            }
            if path.last() != Some(&start) {
                path.push(start);
            }
            path.reverse();
            path.push(start);
            let names: Vec<String> = path
                .iter()
                .map(|f| format!("`{}`", self.fns[*f].name))
                .collect();
            let sig = &self.fns[start];
            let ast::Item::Fn(item) = self.item(sig.item) else {
                continue;
            };
            let next = path.get(1).copied().unwrap_or(start);
            let call_span = calls[start]
                .iter()
                .find(|(t, _)| t.0 as usize == next)
                .map(|(_, s)| *s);
            let msg = if path.len() == 2 {
                format!("function `{}` calls itself", sig.name)
            } else {
                format!(
                    "functions call each other in a cycle: {}",
                    names.join(" -> ")
                )
            };
            let mut d =
                Diagnostic::new(Code::RecursiveFn, msg).at(item.name.span, "recursive function");
            if let Some(s) = call_span {
                d = d.with_label(s, "the cycle starts with this call");
            }
            d = d.with_help("functions cannot recurse; rewrite it with a fixed number of steps");
            self.report(d);
        }
    }

    /// Reports each call where a chain of calls first takes more frame
    /// than `MAX_CALL_CHAIN_WIDTH`: at the call in the function whose chain
    /// is too wide while every chain below it fits (its callers' chains are
    /// too wide because of it, and are not reported again). A frame that
    /// is itself too wide (E0218) or a cycle (E0105) counts as empty here.
    pub(super) fn check_call_chains(
        &mut self,
        fns: &[ir::Function],
        calls: &[Vec<(ir::FnId, Span)>],
    ) {
        use super::limits::{MAX_CALL_CHAIN_WIDTH, MAX_FRAME_WIDTH};
        let n = calls.len().min(fns.len());
        // chain[f]: f's frame plus the widest chain of its callees, and that callee.
        let mut chain: Vec<Option<(u64, Option<usize>)>> = vec![None; n];
        let mut on_path = vec![false; n];
        // Iterative depth-first order, so that a chain of 50,000 functions
        // does not overflow the checker's stack.
        for root in 0..n {
            let mut stack = vec![(root, 0usize)];
            while let Some(&mut (f, ref mut next)) = stack.last_mut() {
                if chain[f].is_some() {
                    stack.pop();
                    continue;
                }
                on_path[f] = true;
                if let Some(&(to, _)) = calls[f].get(*next) {
                    *next += 1;
                    let to = to.0 as usize;
                    if to < n && chain[to].is_none() && !on_path[to] {
                        stack.push((to, 0));
                    }
                    continue;
                }
                let own = u64::from(fns[f].n_locals.max(fns[f].params_width));
                let own = if own > u64::from(MAX_FRAME_WIDTH) {
                    0
                } else {
                    own
                };
                let below = calls[f]
                    .iter()
                    .filter_map(|(to, _)| {
                        let to = to.0 as usize;
                        chain.get(to).copied().flatten().map(|(w, _)| (w, to))
                    })
                    .max_by_key(|&(w, to)| (w, std::cmp::Reverse(to)));
                chain[f] = Some((own + below.map_or(0, |b| b.0), below.map(|b| b.1)));
                on_path[f] = false;
                stack.pop();
            }
        }
        for f in 0..n {
            let Some((width, Some(callee))) = chain[f] else {
                continue;
            };
            let below = chain[callee].map_or(0, |c| c.0);
            if width <= MAX_CALL_CHAIN_WIDTH || below > MAX_CALL_CHAIN_WIDTH {
                continue;
            }
            let Some(&(_, span)) = calls[f].iter().find(|(to, _)| to.0 as usize == callee) else {
                continue;
            };
            // The chain from f down, for the note.
            let mut names = Vec::new();
            let mut at = Some(f);
            while let Some(g) = at {
                if names.len() == 6 {
                    names.push("...".to_string());
                    break;
                }
                names.push(format!("`{}` ({})", fns[g].name, fns[g].n_locals));
                at = chain[g].and_then(|c| c.1);
            }
            let d = Diagnostic::new(
                Code::CallChainTooWide,
                format!(
                    "a chain of calls whose frames take {width} numbers together, more than the {MAX_CALL_CHAIN_WIDTH} a chain may"
                ),
            )
            .at(
                span,
                format!("`{}` takes {} numbers, this call {below} more", fns[f].name, width - below),
            )
            .with_note(format!("the widest chain from here, with each frame's numbers: {}", names.join(" -> ")))
            .with_help("a running chain holds every frame at once; use narrower `let`s or parameters, or call fewer functions deep");
            self.report(d);
        }
    }
}
