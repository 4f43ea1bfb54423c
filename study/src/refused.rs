//! The session's account of what each host refused (`refusals.json` beside `metrics.json`, and a table
//! on stdout): the peers that TLS or access control turned away, merged over the session's jobs.

use std::collections::BTreeMap;
use std::path::Path;

use aibmi_runtime::refusals::Refusal;
use serde::Serialize;

use crate::error::Result;
use crate::job::JobReport;

/// What each host of a lab refused, merged over jobs.
#[derive(Debug, Default, Clone, PartialEq, Serialize)]
pub struct Refused {
    /// Per host (every host that ran a job, with nothing refused too), its refusals.
    pub hosts: BTreeMap<String, Vec<Refusal>>,
}

impl Refused {
    /// Adds the refusals of `reports`: a peer refused the same thing again adds to its count.
    pub fn add(&mut self, reports: &[JobReport]) {
        for r in reports {
            let kept = self.hosts.entry(r.host.clone()).or_default();
            for new in &r.refusals {
                match kept
                    .iter_mut()
                    .find(|k| k.peer == new.peer && k.what == new.what)
                {
                    Some(k) => k.count += new.count,
                    None => kept.push(new.clone()),
                }
            }
        }
    }

    /// How many refusals in all.
    pub fn total(&self) -> u64 {
        self.hosts.values().flatten().map(|r| r.count).sum()
    }

    /// One line per host and refusal, for the operator.
    pub fn lines(&self) -> Vec<String> {
        self.hosts
            .iter()
            .flat_map(|(host, refused)| {
                refused.iter().map(move |r| {
                    format!("{host} refused {}: {} ({} times)", r.peer, r.what, r.count)
                })
            })
            .collect()
    }

    /// Writes `refusals.json` into `out` and prints the lines when anything was refused.
    pub fn write(&self, out: &Path) -> Result<()> {
        crate::session::write_json(&out.join("refusals.json"), self)?;
        if self.total() > 0 {
            println!("\nrefused by TLS or access control:");
            for line in self.lines() {
                println!("  {line}");
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(host: &str, refusals: Vec<Refusal>) -> JobReport {
        JobReport {
            id: 1,
            host: host.into(),
            error: None,
            root: String::new(),
            outputs: Vec::new(),
            trained: None,
            refusals,
        }
    }

    #[test]
    fn the_same_refusal_over_two_jobs_adds_up_and_every_host_is_listed() {
        let arm = |count| Refusal {
            peer: "intruder".into(),
            what: "Put (ingress) on aibmi/s/arm/command".into(),
            count,
        };
        let mut refused = Refused::default();
        refused.add(&[report("robot-pc", vec![arm(3)]), report("amp-pc", vec![])]);
        refused.add(&[report("robot-pc", vec![arm(2)])]);
        assert_eq!(refused.total(), 5);
        assert_eq!(refused.hosts["robot-pc"], [arm(5)]);
        assert!(refused.hosts["amp-pc"].is_empty());
        assert_eq!(
            refused.lines(),
            ["robot-pc refused intruder: Put (ingress) on aibmi/s/arm/command (5 times)"]
        );
    }
}
