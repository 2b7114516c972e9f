//! What `PlanResolution` remembers over an episode, apart from the runtime: the limbs the episode began
//! with, the resolutions planned per limb, and each limb's latest sighting on the quilt. It decides which
//! limbs still have tries, which are given up, and which freed limbs to look at again.

use tuck_api::{Interference, Limb};

#[derive(Clone, Debug, Default)]
pub struct Bookkeeping {
    /// Resolutions a limb of the first list gets.
    max_tries: usize,
    /// Resolutions a limb first seen later gets (mostly a leg the moved quilt now lies beside).
    max_tries_new: usize,
    /// The limbs of the first list given: the interferences the episode began with.
    first_seen: Option<Vec<Limb>>,
    /// Resolutions planned per limb so far.
    tries: Vec<(Limb, usize)>,
    /// The latest sighting of each limb seen on the quilt.
    sightings: Vec<Interference>,
}

impl Bookkeeping {
    pub fn new(max_tries: usize, max_tries_new: usize) -> Bookkeeping {
        Bookkeeping {
            max_tries,
            max_tries_new,
            ..Bookkeeping::default()
        }
    }

    /// Records what is seen on the quilt now: the latest sighting of each limb.
    pub fn saw(&mut self, list: &[Interference]) {
        for seen in list {
            self.sightings.retain(|s| s.limb != seen.limb);
            self.sightings.push(seen.clone());
        }
    }

    /// Fixes the episode's first list, once (the list the first resolution is asked for).
    pub fn begin(&mut self, list: &[Interference]) {
        self.first_seen
            .get_or_insert_with(|| list.iter().map(|i| i.limb).collect());
    }

    /// Resolutions `limb` gets in all.
    pub fn allowed(&self, limb: Limb) -> usize {
        match &self.first_seen {
            Some(first) if !first.contains(&limb) => self.max_tries_new,
            _ => self.max_tries,
        }
    }

    /// Resolutions planned for `limb` so far.
    pub fn tried(&self, limb: Limb) -> usize {
        self.tries.iter().find(|t| t.0 == limb).map_or(0, |t| t.1)
    }

    /// `list` split into the limbs with tries left and those whose tries are spent.
    pub fn split_spent(&self, list: Vec<Interference>) -> (Vec<Interference>, Vec<Interference>) {
        list.into_iter()
            .partition(|i| self.tried(i.limb) < self.allowed(i.limb))
    }

    /// Counts one resolution for each of `limbs`.
    pub fn planned(&mut self, limbs: &[Limb]) {
        for &limb in limbs {
            match self.tries.iter_mut().find(|t| t.0 == limb) {
                Some(t) => t.1 += 1,
                None => self.tries.push((limb, 1)),
            }
        }
    }

    /// The limbs whose tries are spent, in the order they were first tried.
    pub fn given_up(&self) -> Vec<Limb> {
        self.tries
            .iter()
            .filter(|t| t.1 >= self.allowed(t.0))
            .map(|t| t.0)
            .collect()
    }

    /// Limbs seen on the quilt that no plan has been made for yet, enveloped at least `min`.
    pub fn untried_sightings(&self, min: f32) -> impl Iterator<Item = &Interference> {
        self.sightings
            .iter()
            .filter(|s| self.tried(s.limb) == 0)
            .filter(move |s| s.envelopment >= min)
    }

    /// Latest sightings of limbs planned for before that `list` no longer shows: to be checked again.
    pub fn resolved_not_in<'a>(
        &'a self,
        list: &'a [Interference],
    ) -> impl Iterator<Item = &'a Interference> {
        self.sightings
            .iter()
            .filter(|s| self.tried(s.limb) > 0)
            .filter(|s| !list.iter().any(|i| i.limb == s.limb))
    }

    /// Latest sightings of limbs planned for that still have tries left.
    pub fn recheck(&self) -> Vec<Interference> {
        self.sightings
            .iter()
            .filter(|s| {
                let tried = self.tried(s.limb);
                tried > 0 && tried < self.allowed(s.limb)
            })
            .cloned()
            .collect()
    }

    /// The other leg's latest sighting, when `leg` is a leg.
    pub fn other_leg(&self, leg: Limb) -> Option<&Interference> {
        self.sightings
            .iter()
            .find(|s| !s.limb.is_upper() && s.limb != leg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seen(limb: Limb, envelopment: f32) -> Interference {
        Interference {
            limb,
            envelopment,
            points: Vec::new(),
            mask: None,
            lowest: [0.0, 0.0],
        }
    }

    #[test]
    fn a_limb_of_the_first_list_gets_max_tries_a_later_one_max_tries_new() {
        let mut b = Bookkeeping::new(2, 1);
        let first = [seen(Limb::LeftLeg, 1.0)];
        b.saw(&first);
        b.begin(&first);
        b.begin(&[seen(Limb::RightArm, 1.0)]); // only the first list counts
        assert_eq!(b.allowed(Limb::LeftLeg), 2);
        assert_eq!(b.allowed(Limb::RightArm), 1);
        b.planned(&[Limb::LeftLeg, Limb::RightArm]);
        assert_eq!(b.given_up(), vec![Limb::RightArm]);
        let (left, spent) =
            b.split_spent(vec![seen(Limb::LeftLeg, 1.0), seen(Limb::RightArm, 1.0)]);
        assert_eq!(
            left.iter().map(|i| i.limb).collect::<Vec<_>>(),
            [Limb::LeftLeg]
        );
        assert_eq!(
            spent.iter().map(|i| i.limb).collect::<Vec<_>>(),
            [Limb::RightArm]
        );
        b.planned(&[Limb::LeftLeg]);
        assert_eq!(b.tried(Limb::LeftLeg), 2);
        assert_eq!(b.given_up(), vec![Limb::LeftLeg, Limb::RightArm]);
    }

    #[test]
    fn sightings_keep_the_latest_and_say_what_to_look_at_again() {
        let mut b = Bookkeeping::new(2, 2);
        b.saw(&[seen(Limb::LeftLeg, 0.2), seen(Limb::RightLeg, 0.9)]);
        b.begin(&[seen(Limb::LeftLeg, 0.2), seen(Limb::RightLeg, 0.9)]);
        b.saw(&[seen(Limb::LeftLeg, 0.8)]);
        // Untried, enveloped at least 0.5: both legs now (the left one's latest sighting is 0.8).
        let untried: Vec<Limb> = b.untried_sightings(0.5).map(|s| s.limb).collect();
        assert_eq!(untried, [Limb::RightLeg, Limb::LeftLeg]);
        b.planned(&[Limb::LeftLeg]);
        assert_eq!(b.untried_sightings(0.5).count(), 1);
        // The left leg was resolved and is no longer listed: look at it again, tries left.
        let now = [seen(Limb::RightLeg, 0.9)];
        let again: Vec<Limb> = b.resolved_not_in(&now).map(|s| s.limb).collect();
        assert_eq!(again, [Limb::LeftLeg]);
        assert_eq!(b.recheck().len(), 1);
        b.planned(&[Limb::LeftLeg]);
        assert!(b.recheck().is_empty(), "its tries are spent");
        assert_eq!(
            b.other_leg(Limb::LeftLeg).map(|s| s.limb),
            Some(Limb::RightLeg)
        );
        assert_eq!(
            b.other_leg(Limb::RightLeg).map(|s| s.limb),
            Some(Limb::LeftLeg)
        );
    }
}
