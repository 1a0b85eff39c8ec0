//! The host's side of the heartbeat watchdog: which nodes are heard from,
//! which are late, which report faults. Pure: the caller feeds it every
//! heartbeat (or any frame that proves a node alive) with its receive time
//! and asks for the verdict each tick.
//!
//! A node is lost when nothing was heard from it for more than
//! `missed_periods` heartbeat periods (default 3, the rig config's value).
//! The sled node runs the mirror image of this on its side: if the host's
//! heartbeat stops, it goes safe on its own.

use crate::state::Nanos;

/// One watched node.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeWatch {
    pub name: String,
    pub period_ns: Nanos,
    pub missed_periods: u32,
    last_heard: Option<Nanos>,
    fault: Option<String>,
}

/// The verdict on every node at one instant.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Health {
    /// Nodes never heard from.
    pub never_heard: Vec<String>,
    /// Nodes heard from once but silent for too long: `(name, silent for ns)`.
    pub lost: Vec<(String, Nanos)>,
    /// Nodes that report a fault: `(name, fault text)`.
    pub faulted: Vec<(String, String)>,
}

impl Health {
    /// Every node heard recently and none faulted.
    pub fn all_healthy(&self) -> bool {
        self.never_heard.is_empty() && self.lost.is_empty() && self.faulted.is_empty()
    }
}

/// Watches every node of the rig.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Watchdog {
    nodes: Vec<NodeWatch>,
}

impl Watchdog {
    /// An empty watchdog; add nodes with [`Watchdog::watch`].
    pub fn new() -> Self {
        Self::default()
    }

    /// Watches a node with heartbeat `period_ns`, lost after `missed_periods`
    /// periods of silence. Returns its index for [`Watchdog::heard`].
    pub fn watch(
        &mut self,
        name: impl Into<String>,
        period_ns: Nanos,
        missed_periods: u32,
    ) -> usize {
        self.nodes.push(NodeWatch {
            name: name.into(),
            period_ns,
            missed_periods: missed_periods.max(1),
            last_heard: None,
            fault: None,
        });
        self.nodes.len() - 1
    }

    /// The watched nodes.
    pub fn nodes(&self) -> &[NodeWatch] {
        &self.nodes
    }

    /// Index of a node by name.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.nodes.iter().position(|n| n.name == name)
    }

    /// Records that node `idx` was heard at `now`, with its fault (if its
    /// heartbeat reports one) or `None` when it reports healthy.
    pub fn heard(&mut self, idx: usize, now: Nanos, fault: Option<String>) {
        if let Some(n) = self.nodes.get_mut(idx) {
            n.last_heard = Some(n.last_heard.map_or(now, |t| t.max(now)));
            n.fault = fault;
        }
    }

    /// The first node (by index) heard once and silent for too long at
    /// `now`, with how long it has been silent. Allocation-free: the
    /// control thread calls this every tick.
    pub fn first_lost(&self, now: Nanos) -> Option<(usize, Nanos)> {
        self.nodes.iter().enumerate().find_map(|(i, n)| {
            let t = n.last_heard?;
            let silent = now.saturating_sub(t);
            (silent > n.period_ns.saturating_mul(n.missed_periods as u64)).then_some((i, silent))
        })
    }

    /// Every node heard and none silent for too long at `now` (faults are
    /// not considered). Allocation-free.
    pub fn all_heard(&self, now: Nanos) -> bool {
        self.nodes.iter().all(|n| n.last_heard.is_some()) && self.first_lost(now).is_none()
    }

    /// The verdict at `now`.
    pub fn check(&self, now: Nanos) -> Health {
        let mut h = Health::default();
        for n in &self.nodes {
            match n.last_heard {
                None => h.never_heard.push(n.name.clone()),
                Some(t) => {
                    let silent = now.saturating_sub(t);
                    if silent > n.period_ns.saturating_mul(n.missed_periods as u64) {
                        h.lost.push((n.name.clone(), silent));
                    }
                }
            }
            if let Some(f) = &n.fault {
                h.faulted.push((n.name.clone(), f.clone()));
            }
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: Nanos = 1_000_000;

    #[test]
    fn a_node_is_lost_after_the_configured_missed_periods() {
        let mut w = Watchdog::new();
        let sled = w.watch("sled", 10 * MS, 3);
        let daq = w.watch("daq1", 20 * MS, 3);
        let h = w.check(0);
        assert!(!w.all_heard(0) && w.first_lost(0).is_none());
        assert_eq!(h.never_heard, vec!["sled".to_string(), "daq1".to_string()]);
        assert!(!h.all_healthy());

        w.heard(sled, 100 * MS, None);
        w.heard(daq, 100 * MS, None);
        assert!(
            w.check(130 * MS).all_healthy(),
            "exactly 3 periods silent is still alive"
        );
        let h = w.check(131 * MS);
        assert_eq!(h.lost, vec![("sled".to_string(), 31 * MS)]);
        assert!(w.check(160 * MS).lost.iter().all(|(n, _)| n == "sled"));
        assert_eq!(w.check(161 * MS).lost.len(), 2);
        assert_eq!(w.first_lost(131 * MS), Some((sled, 31 * MS)));
        assert!(w.all_heard(130 * MS) && !w.all_heard(131 * MS));
        // Heard again: healthy again.
        w.heard(sled, 170 * MS, None);
        w.heard(daq, 170 * MS, None);
        assert!(w.check(171 * MS).all_healthy());
    }

    #[test]
    fn faults_are_reported_and_cleared_by_a_healthy_heartbeat() {
        let mut w = Watchdog::new();
        let sled = w.watch("sled", 10 * MS, 3);
        w.heard(sled, 0, Some("valve current".into()));
        let h = w.check(1);
        assert_eq!(h.faulted, vec![("sled".into(), "valve current".into())]);
        w.heard(sled, 5 * MS, None);
        assert!(w.check(6 * MS).all_healthy());
    }

    #[test]
    fn an_out_of_order_receive_time_never_moves_last_heard_back() {
        let mut w = Watchdog::new();
        let n = w.watch("daq2", 10 * MS, 3);
        w.heard(n, 50 * MS, None);
        w.heard(n, 10 * MS, None);
        assert!(w.check(80 * MS).all_healthy());
    }
}
