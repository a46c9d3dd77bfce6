//! Removes the stale iceoryx2 resources of dead deburr processes under a prefix, the supported
//! way (never by deleting /dev/shm files by hand), and lists the nodes that are left.
//!
//! `cargo run -p deburr-ipc --example iox_cleanup -- [PREFIX]` (default: `$DEBURR_IOX_PREFIX`,
//! else iceoryx2's `iox2_`).

use deburr_ipc::iceoryx2::prelude::{CallbackProgression, Node, NodeState};
use deburr_ipc::{build_config, create_node, IpcService};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let prefix = std::env::args().nth(1);
    let config = build_config(None, prefix.as_deref())?;
    // Creating a node removes the resources of every dead node under the prefix.
    let node = create_node(&config, "deburr-iox-cleanup")?;
    let me = *node.id();
    let mut alive = 0;
    Node::<IpcService>::list(&config, |state| {
        match &state {
            NodeState::Alive(view) if *state.node_id() != me => {
                alive += 1;
                println!("alive: {view:?}");
            }
            NodeState::Alive(_) => {}
            other => println!("not cleaned: {other:?}"),
        }
        CallbackProgression::Continue
    })?;
    println!(
        "prefix {}: {alive} other live node(s)",
        deburr_ipc::prefix_of(&config)
    );
    Ok(())
}
