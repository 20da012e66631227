//! Recursive functions: cycles in the call graph, each reported once with
//! its shortest cycle.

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
}
