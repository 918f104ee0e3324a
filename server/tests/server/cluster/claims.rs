//! Claims and leases in the shared store itself: the order and limits of
//! one server across several, check points, and leases of studies and of
//! parts that run out.

use std::sync::Arc;
use std::time::Duration;

use rmuq_proto::v1::State;
use rmuq_server::store::claims::{ClaimRequest, Renewal};
use rmuq_server::store::{Fence, Location, NewStudy, Outcome, Store, StoreError, StoredWindow, StudyId};

use crate::postgres::Cluster;

async fn open(cluster: &Cluster) -> Arc<dyn Store> {
    Location::Postgres(cluster.url.clone()).open().await.unwrap()
}

async fn queue(store: &Arc<dyn Store>, owner: &str, priority: i32) -> StudyId {
    let new = NewStudy {
        owner: owner.into(),
        priority,
        request_id: String::new(),
        spec: vec![1],
        total_steps: 10,
        sample_steps: 100,
        create_time: 1,
    };
    store.insert(new).await.unwrap().id
}

fn request(server: &str, lease: Duration, max_running_per_owner: usize) -> ClaimRequest {
    ClaimRequest { server: server.into(), lease, max_running_per_owner, time: 2 }
}

async fn claim(store: &Arc<dyn Store>, request: &ClaimRequest) -> Option<(StudyId, u32)> {
    let claimed = store.claims().unwrap().claim(request).await.unwrap()?;
    let row = claimed.row;
    assert_eq!(row.state, State::Running);
    assert_eq!(claimed.taken_over, row.attempts > 1, "in these tests a second attempt is always a takeover");
    Some((row.id, row.attempts))
}

#[tokio::test]
async fn claims_from_two_servers_keep_one_server_s_order_priority_then_turns_then_age() {
    let cluster = Cluster::start();
    let (a, b) = (open(&cluster).await, open(&cluster).await);
    let ann: Vec<StudyId> = [queue(&a, "ann", 0).await, queue(&a, "ann", 0).await, queue(&a, "ann", 0).await].into();
    let bob = queue(&b, "bob", 0).await;
    let cy = queue(&b, "cy", 5).await;
    let lease = Duration::from_secs(60);
    let mut order = Vec::new();
    for k in 0.. {
        let (store, server) = if k % 2 == 0 { (&a, "a") } else { (&b, "b") };
        let Some((id, attempt)) = claim(store, &request(server, lease, 0)).await else { break };
        assert_eq!(attempt, 1);
        order.push(id);
    }
    // As crate::scheduler orders one server's queue: cy's urgent study, then
    // the owners in turn, each oldest first.
    assert_eq!(order, vec![cy, ann[0], bob, ann[1], ann[2]]);
    a.close().await.unwrap();
    b.close().await.unwrap();
}

#[tokio::test]
async fn a_per_owner_running_limit_holds_across_servers() {
    let cluster = Cluster::start();
    let (a, b) = (open(&cluster).await, open(&cluster).await);
    let ann = [queue(&a, "ann", 0).await, queue(&a, "ann", 0).await];
    let bob = queue(&a, "bob", 0).await;
    let lease = Duration::from_secs(60);
    assert_eq!(claim(&a, &request("a", lease, 1)).await, Some((ann[0], 1)));
    assert_eq!(claim(&b, &request("b", lease, 1)).await, Some((bob, 1)), "ann is at her limit on server a");
    assert_eq!(claim(&b, &request("b", lease, 1)).await, None, "ann's second study waits");
    assert_eq!(b.claims().unwrap().queued_by("ann").await.unwrap(), (1, 100));
    a.finish(ann[0], Fence::Attempt(1), Outcome::Succeeded(vec![]), 3).await.unwrap();
    assert_eq!(claim(&b, &request("b", lease, 1)).await, Some((ann[1], 1)));
    assert_eq!(b.claims().unwrap().queued_by("ann").await.unwrap(), (0, 0));
    a.close().await.unwrap();
    b.close().await.unwrap();
}

#[tokio::test]
async fn a_check_point_is_recorded_by_the_holder_alone_and_read_by_every_server() {
    let cluster = Cluster::start();
    let (a, b) = (open(&cluster).await, open(&cluster).await);
    let id = queue(&a, "ann", 0).await;
    let (sa, sb) = (a.parts().unwrap(), b.parts().unwrap());
    assert_eq!(sb.last_check(id).await.unwrap(), None, "nothing before the first check");
    let fenced = |r: Result<(), StoreError>| matches!(r, Err(StoreError::Fenced(f)) if f == id);
    assert!(fenced(sa.put_check(id, Fence::Attempt(1), vec![1]).await), "no run holds the study yet");
    assert_eq!(claim(&a, &request("a", Duration::from_secs(60), 0)).await, Some((id, 1)));
    sa.put_check(id, Fence::Attempt(1), vec![1]).await.unwrap();
    sa.put_check(id, Fence::Attempt(1), vec![2]).await.unwrap();
    assert_eq!(sb.last_check(id).await.unwrap(), Some(vec![2]), "the other server reads the last one");
    assert!(fenced(sb.put_check(id, Fence::Attempt(2), vec![3]).await), "another attempt may not write");
    a.close().await.unwrap();
    b.close().await.unwrap();
}

#[tokio::test]
async fn a_lease_that_runs_out_hands_the_study_over_and_fences_the_old_holder() {
    let cluster = Cluster::start();
    let (a, b) = (open(&cluster).await, open(&cluster).await);
    let id = queue(&a, "ann", 0).await;
    let lease = Duration::from_millis(400);
    assert_eq!(claim(&a, &request("a", lease, 0)).await, Some((id, 1)));
    let window = |k: u64| StoredWindow { first_step: k, end_step: k + 1, body: vec![k as u8] };
    a.put_window(id, Fence::Attempt(1), window(0)).await.unwrap();
    for _ in 0..3 {
        // Renewed in time, the study stays a's however long it runs.
        tokio::time::sleep(lease / 2).await;
        let renewal = a.claims().unwrap().renew(id, 1, lease).await.unwrap();
        assert_eq!(renewal, Renewal { cancel_requested: false });
        assert_eq!(claim(&b, &request("b", lease, 0)).await, None);
    }
    // a stops renewing (it died, or lost the network): once the lease has
    // run out, b takes the study over as attempt 2.
    tokio::time::sleep(lease + Duration::from_millis(200)).await;
    assert_eq!(claim(&b, &request("b", lease, 0)).await, Some((id, 2)));
    let fenced = |r: Result<(), StoreError>| matches!(r, Err(StoreError::Fenced(f)) if f == id);
    assert!(matches!(a.claims().unwrap().renew(id, 1, lease).await, Err(StoreError::Fenced(_))));
    assert!(fenced(a.put_window(id, Fence::Attempt(1), window(1)).await), "a's late window is refused");
    assert!(fenced(a.finish(id, Fence::Attempt(1), Outcome::Succeeded(vec![]), 9).await), "so is its end");
    // A cancel asked anywhere reaches the holder with its next renewal.
    assert!(a.claims().unwrap().request_cancel(id).await.unwrap());
    let renewal = b.claims().unwrap().renew(id, 2, lease).await.unwrap();
    assert!(renewal.cancel_requested);
    b.finish(id, Fence::Attempt(2), Outcome::Cancelled(vec![]), 9).await.unwrap();
    let row = b.get(id).await.unwrap().unwrap();
    assert_eq!((row.state, row.attempts, row.steps_done), (State::Cancelled, 2, 1));
    assert!(!a.claims().unwrap().request_cancel(id).await.unwrap(), "a finished study is not running");
    a.close().await.unwrap();
    b.close().await.unwrap();
}

#[tokio::test]
async fn a_part_s_lease_that_runs_out_hands_it_over_and_the_study_s_end_fences_every_part() {
    let cluster = Cluster::start();
    let (a, b) = (open(&cluster).await, open(&cluster).await);
    let id = queue(&a, "ann", 0).await;
    assert_eq!(claim(&a, &request("a", Duration::from_secs(60), 0)).await, Some((id, 1)));
    let (sa, sb) = (a.parts().unwrap(), b.parts().unwrap());
    // The nominal part, a parametric part and a random-matrix part.
    const ALL: [u32; 3] = [0, 1, 2];
    sa.split(id, &[(0, false), (1, false), (2, true)]).await.unwrap();
    sb.split(id, &[(0, false), (1, false), (2, true)]).await.unwrap(); // a second split (a new holder) changes nothing
    let lease = Duration::from_millis(400);
    let first = sa.claim_part("a", lease).await.unwrap().unwrap();
    assert_eq!((first.study, first.part, first.attempt, first.sigmas.as_deref()), (id, 0, 1, None));
    let second = sb.claim_part("b", lease).await.unwrap().unwrap();
    assert_eq!((second.part, second.attempt), (1, 1));
    assert!(sb.claim_part("b", lease).await.unwrap().is_none(), "the random-matrix part waits for part 0");
    sa.put_part_window(id, 0, 1, 0, vec![7]).await.unwrap();
    // a stops renewing: b takes part 0 over as attempt 2, and a is fenced.
    tokio::time::sleep(lease + Duration::from_millis(200)).await;
    sb.renew_part(id, 1, 1, Duration::from_secs(60)).await.unwrap();
    let again = sb.claim_part("b", lease).await.unwrap().unwrap();
    assert_eq!((again.part, again.attempt), (0, 2));
    let fenced = |r: Result<(), StoreError>| matches!(r, Err(StoreError::Fenced(f)) if f == id);
    assert!(fenced(sa.renew_part(id, 0, 1, lease).await));
    assert!(fenced(sa.put_part_window(id, 0, 1, 1, vec![8]).await), "a's late window is refused");
    assert!(fenced(sa.finish_part(id, 0, 1, Some(vec![1])).await), "so is its end");
    // The rerun's window 0 is the one already stored; its end hands part 2 its dispersions.
    sb.put_part_window(id, 0, 2, 0, vec![7]).await.unwrap();
    assert_eq!(sb.part_windows(id, 0, &ALL).await.unwrap(), vec![(0, vec![7])]);
    sb.finish_part(id, 0, 2, Some(vec![9, 9])).await.unwrap();
    let third = sb.claim_part("b", lease).await.unwrap().unwrap();
    assert_eq!((third.part, third.sigmas), (2, Some(vec![9, 9])));
    sb.put_part_window(id, 2, 1, 0, vec![5]).await.unwrap();
    assert_eq!(sa.part_windows_stored(id, 0, &ALL).await.unwrap(), 2);
    // The reads count and return only the parts asked for (a stage of a study run until precise).
    assert_eq!(sa.part_windows_stored(id, 0, &[1, 2]).await.unwrap(), 1);
    assert_eq!(sa.part_windows(id, 0, &[2]).await.unwrap(), vec![(2, vec![5])]);
    // A later stage's part joins the split and is claimed like the others.
    sa.split(id, &[(3, true)]).await.unwrap();
    let fourth = sa.claim_part("a", Duration::from_secs(60)).await.unwrap().unwrap();
    assert_eq!((fourth.part, fourth.sigmas), (3, Some(vec![9, 9])));
    // The study's end removes its parts: every part still running is fenced.
    a.finish(id, Fence::Attempt(1), Outcome::Cancelled(vec![]), 9).await.unwrap();
    assert!(fenced(sb.put_part_window(id, 1, 1, 0, vec![6]).await));
    assert!(fenced(sb.renew_part(id, 2, 1, lease).await));
    assert_eq!(sa.part_windows_stored(id, 0, &ALL).await.unwrap(), 0);
    assert!(sa.claim_part("a", lease).await.unwrap().is_none());
    a.close().await.unwrap();
    b.close().await.unwrap();
}
