//! Sending and receiving `VehicleState` through `Transport` ports allocates nothing per message
//! once the ports exist and have carried a few messages: a counting global allocator proves it.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use config::wire::VehicleState;
use plumbing::transport::Transport;

/// The system allocator, counting the allocations made by the thread that enabled counting.
struct CountingAllocator;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn note_allocation() {
    // `try_with`: a thread being torn down has no locals left; its allocations do not matter.
    let _ = COUNTING.try_with(|on| {
        if on.get() {
            let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        }
    });
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note_allocation();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

/// Allocations made on this thread while `f` runs.
fn allocations_during(f: impl FnOnce()) -> u64 {
    ALLOCATIONS.with(|n| n.set(0));
    COUNTING.with(|on| on.set(true));
    f();
    COUNTING.with(|on| on.set(false));
    ALLOCATIONS.with(|n| n.get())
}

fn state(sequence: u64) -> VehicleState {
    VehicleState {
        sequence,
        ..VehicleState::plain(
            3,
            sequence * 2,
            sequence as f64 * 0.04,
            [1.0, 2.0, 3.0],
            [10.0, 0.0, 0.0],
        )
    }
}

/// Removes a run's shared memory and root when dropped, so a failed assertion leaves nothing.
struct RemoveRunOnDrop(String, String);

impl Drop for RemoveRunOnDrop {
    fn drop(&mut self) {
        let _ = config::ipc::remove_run_files(&self.0, &self.1);
    }
}

/// A publisher and a subscriber of one radio cell of their own run, warmed up with 1000
/// messages; counts allocations of sending and of receiving 100 000 more, separately.
fn count_allocations(tag: &str) -> (u64, u64) {
    let run = format!("noalloc-{}-{tag}", std::process::id());
    let root = format!("{}/urban-swarm-test-{run}/", std::env::temp_dir().display());
    let _cleanup = RemoveRunOnDrop(run.clone(), root.clone());
    let transport = Transport::join(&run, &root, 16, "noalloc").expect("join run");
    let cell = transport.names().radio_cell(2, -1);
    let publisher = transport.publisher::<VehicleState>(&cell).expect("publisher");
    let subscriber = transport.subscriber::<VehicleState>(&cell).expect("subscriber");

    // Exactly as the agents do: send_copy, then receive and copy the state out.
    let send = |sequence: u64| publisher.send_copy(state(sequence)).expect("send");
    let receive = || -> VehicleState { *subscriber.receive().expect("receive").expect("a sample") };
    for sequence in 0..1_000 {
        send(sequence);
        assert_eq!(receive(), state(sequence));
    }

    let messages = 100_000;
    let (mut sends, mut receives, mut intact) = (0, 0, 0u64);
    for sequence in 1_000..1_000 + messages {
        sends += allocations_during(|| {
            send(sequence);
        });
        receives += allocations_during(|| {
            if receive() == state(sequence) {
                intact += 1;
            }
        });
    }
    assert_eq!(intact, messages, "every message arrives intact");

    // The counter itself works: an allocation on this thread is seen.
    assert!(allocations_during(|| drop(std::hint::black_box(vec![0u8; 64]))) >= 1);

    drop((publisher, subscriber, transport));
    (sends, receives)
}

#[test]
fn vehicle_state_receive_through_transport_allocates_nothing_per_message() {
    let (_, receives) = count_allocations("rx");
    assert_eq!(receives, 0, "{receives} allocations receiving 100 000 messages");
}

/// iceoryx2 0.10 boxes one reference-counted handle (`Rc<ChunkMutInnerSharedState>`,
/// `SampleMutUninit::new`) for every loaned sample, `send_copy` included; our code adds none.
/// Pinned at exactly one so that any allocation of ours, or a fix upstream, shows here.
#[test]
fn vehicle_state_send_through_transport_allocates_only_iceoryx2s_sample_handle() {
    let (sends, _) = count_allocations("tx");
    assert_eq!(sends, 100_000, "allocations sending 100 000 messages");
}
