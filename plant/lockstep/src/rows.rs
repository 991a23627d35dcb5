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

    /// Every row, as slices (for [`Logs::push_rows`](crate::log::Logs::push_rows)).
    pub fn as_slice(&self) -> RowsSlice<'_> {
        self.slice_from(0)
    }

    /// The rows from the `first`-th trajectory row on: those trajectory and adaptation rows and
    /// their link rows (the rest of what [`iter`](Self::iter) yields after `first` items).
    pub fn slice_from(&self, first: usize) -> RowsSlice<'_> {
        let first = first.min(self.trajectory.len());
        // The link rows of the rows before `first`, matched as `iter` matches them.
        let mut links = 0;
        for row in &self.trajectory[..first] {
            if self
                .link
                .get(links)
                .is_some_and(|l| l.tick == row.tick && l.robot == row.robot)
            {
                links += 1;
            }
        }
        RowsSlice {
            trajectory: &self.trajectory[first..],
            adaptation: &self.adaptation[first.min(self.adaptation.len())..],
            link: &self.link[links..],
        }
    }
}

/// Rows of a [`TickRows`] as slices, in tick and then robot-id order (docs/model.md §8): its
/// trajectory rows from one on ([`TickRows::slice_from`]), their adaptation rows (one each) and
/// their link rows.
#[derive(Clone, Copy, Debug, Default)]
pub struct RowsSlice<'a> {
    /// `trajectory.csv`.
    pub trajectory: &'a [TrajectoryRow],
    /// `adaptation.csv`, one per trajectory row.
    pub adaptation: &'a [AdaptationRow],
    /// `link.csv`: the followers' that sense their leader.
    pub link: &'a [LinkRow],
}

impl<'a> RowsSlice<'a> {
    /// The rows tick by tick: for each tick, in order, its rows.
    pub fn ticks(self) -> impl Iterator<Item = RowsSlice<'a>> {
        let mut rest = self;
        std::iter::from_fn(move || {
            let k = rest.trajectory.first()?.tick;
            // Rows are in tick order: the tick's rows are a prefix of each list.
            let n = rest.trajectory.partition_point(|r| r.tick == k);
            let a = rest.adaptation.partition_point(|r| r.tick == k);
            let l = rest.link.partition_point(|r| r.tick == k);
            let tick = RowsSlice {
                trajectory: &rest.trajectory[..n],
                adaptation: &rest.adaptation[..a],
                link: &rest.link[..l],
            };
            rest = RowsSlice {
                trajectory: &rest.trajectory[n..],
                adaptation: &rest.adaptation[a..],
                link: &rest.link[l..],
            };
            Some(tick)
        })
    }
}
