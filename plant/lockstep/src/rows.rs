//! The rows one tick adds to each log.

use crate::log::{AdaptationRow, LinkRow, TrajectoryRow, WarningRow};

/// The rows of one or more ticks, in tick and then robot-id order.
#[derive(Debug, Default, Clone)]
pub struct TickRows {
    /// `trajectory.csv`.
    pub trajectory: Vec<TrajectoryRow>,
    /// `adaptation.csv`, one per trajectory row.
    pub adaptation: Vec<AdaptationRow>,
    /// `link.csv`: one row per follower that senses its leader.
    pub link: Vec<LinkRow>,
    /// `warnings.csv`: a row where a robot's warning begins or ends.
    pub warnings: Vec<WarningRow>,
}

impl TickRows {
    /// Empties every list (keeping their memory).
    pub fn clear(&mut self) {
        self.trajectory.clear();
        self.adaptation.clear();
        self.link.clear();
        self.warnings.clear();
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.trajectory.is_empty()
    }

    /// The rows in log order: each trajectory row with its adaptation row and, for a follower,
    /// its link row.
    pub fn iter(&self) -> impl Iterator<Item = (&TrajectoryRow, &AdaptationRow, Option<&LinkRow>)> {
        let mut links = self.link.iter().peekable();
        self.trajectory
            .iter()
            .zip(&self.adaptation)
            .map(move |(row, nn)| {
                let link = links.next_if(|l| l.tick == row.tick && l.robot == row.robot);
                (row, nn, link)
            })
    }
}
