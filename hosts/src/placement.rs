//! Which host flies which vehicle: by region.
//!
//! The start area is cut into as many strips as there are hosts, west to east: the vehicles
//! sorted by their start position's x (then y, then id) and dealt out in equal runs, the
//! first hosts taking one more when the count does not divide. Vehicles that start side by
//! side share a host, so the radio cells they share at the start, the busiest of the run,
//! stay within one host's shared memory; a vehicle stays on its host all its flight.

/// The host (index into the host list) of each vehicle, by id.
pub fn by_region(starts_m: &[[f64; 3]], hosts: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..starts_m.len()).collect();
    order.sort_by(|&a, &b| {
        let (pa, pb) = (starts_m[a], starts_m[b]);
        pa[0]
            .total_cmp(&pb[0])
            .then(pa[1].total_cmp(&pb[1]))
            .then(a.cmp(&b))
    });
    let hosts = hosts.max(1);
    let (base, extra) = (order.len() / hosts, order.len() % hosts);
    let mut host_of = vec![0; starts_m.len()];
    let mut next = 0;
    for h in 0..hosts {
        let take = base + usize::from(h < extra);
        for &id in &order[next..next + take] {
            host_of[id] = h;
        }
        next += take;
    }
    host_of
}

/// One line per host: its vehicles as ranges of ids, and the strip of x they start in.
pub fn describe(host_of: &[usize], starts_m: &[[f64; 3]], names: &[String]) -> Vec<String> {
    names
        .iter()
        .enumerate()
        .map(|(h, name)| {
            let ids: Vec<u32> = (0..host_of.len() as u32)
                .filter(|&i| host_of[i as usize] == h)
                .collect();
            let xs = ids.iter().map(|&i| starts_m[i as usize][0]);
            let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                (lo.min(x), hi.max(x))
            });
            let strip = if ids.is_empty() {
                "no vehicle".to_string()
            } else {
                format!("start x {lo:.1} to {hi:.1} m")
            };
            format!(
                "host {name}: {} vehicles ({}), {strip}",
                ids.len(),
                id_ranges(&ids)
            )
        })
        .collect()
}

/// `0-3, 7, 9-10` for a sorted list of ids.
pub fn id_ranges(ids: &[u32]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < ids.len() {
        let mut j = i;
        while j + 1 < ids.len() && ids[j + 1] == ids[j] + 1 {
            j += 1;
        }
        parts.push(if i == j {
            ids[i].to_string()
        } else {
            format!("{}-{}", ids[i], ids[j])
        });
        i = j + 1;
    }
    parts.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vehicles_are_dealt_west_to_east_in_equal_strips() {
        // Two columns of three, given east column first.
        let starts = [
            [10.0, 0.0, 0.0],
            [10.0, 5.0, 0.0],
            [10.0, 10.0, 0.0],
            [0.0, 0.0, 0.0],
            [0.0, 5.0, 0.0],
            [0.0, 10.0, 0.0],
        ];
        assert_eq!(by_region(&starts, 2), vec![1, 1, 1, 0, 0, 0]);
        assert_eq!(by_region(&starts, 4), vec![1, 2, 3, 0, 0, 1]);
        assert_eq!(by_region(&starts, 1), vec![0; 6]);
        let lines = describe(&by_region(&starts, 2), &starts, &["a".into(), "b".into()]);
        assert_eq!(lines[0], "host a: 3 vehicles (3-5), start x 0.0 to 0.0 m");
        assert_eq!(id_ranges(&[0, 1, 2, 5, 7, 8]), "0-2, 5, 7-8");
    }
}
