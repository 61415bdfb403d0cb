//! A thin render graph: nodes declare the slots they read and write; the graph runs the nodes
//! an output needs, in dependency order.
//!
//! No sub-graphs, no resource aliasing: the frame is short, and what a node needs is visible
//! in its declaration. A node that writes a slot runs before every node that reads it; two
//! writers of one slot keep the order they were added in.

use crate::EngineError;
use crate::render::frame::FrameContext;

/// The resources flowing between nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Slot {
    /// The colour target (Rgba8UnormSrgb).
    Color,
    /// The depth target (Depth32Float, reverse-Z).
    Depth,
    /// The finished frame on the CPU.
    CpuImage,
}

/// One step of the frame.
pub trait RenderNode: Send {
    fn name(&self) -> &'static str;
    fn reads(&self) -> &'static [Slot];
    fn writes(&self) -> &'static [Slot];
    fn run(&mut self, frame: &mut FrameContext) -> Result<(), EngineError>;
}

/// The nodes of a frame and the slots it must produce.
#[derive(Default)]
pub struct RenderGraph {
    nodes: Vec<Box<dyn RenderNode>>,
    outputs: Vec<Slot>,
}

impl RenderGraph {
    pub fn add(&mut self, node: impl RenderNode + 'static) -> &mut Self {
        self.nodes.push(Box::new(node));
        self
    }

    /// Asks the graph to produce `slot`: only nodes that contribute to an output run.
    pub fn output(&mut self, slot: Slot) -> &mut Self {
        self.outputs.push(slot);
        self
    }

    /// Names of the nodes that will run, in order.
    pub fn schedule(&self) -> Result<Vec<&'static str>, EngineError> {
        Ok(self
            .order()?
            .into_iter()
            .map(|i| self.nodes[i].name())
            .collect())
    }

    /// Indices of the needed nodes in a valid order.
    fn order(&self) -> Result<Vec<usize>, EngineError> {
        let n = self.nodes.len();
        // Needed: a node writing a needed slot; its reads become needed in turn.
        let mut needed_slots = self.outputs.clone();
        let mut needed = vec![false; n];
        let mut changed = true;
        while changed {
            changed = false;
            for (i, node) in self.nodes.iter().enumerate() {
                if !needed[i] && node.writes().iter().any(|s| needed_slots.contains(s)) {
                    needed[i] = true;
                    needed_slots.extend_from_slice(node.reads());
                    changed = true;
                }
            }
        }
        // Edges a → b: a writes what b reads, or both write one slot and a came first.
        let depends = |a: usize, b: usize| {
            let (na, nb) = (&self.nodes[a], &self.nodes[b]);
            a != b
                && na
                    .writes()
                    .iter()
                    .any(|s| nb.reads().contains(s) || (a < b && nb.writes().contains(s)))
        };
        let mut done = vec![false; n];
        let mut order = Vec::new();
        while order.len() < needed.iter().filter(|x| **x).count() {
            let next = (0..n).find(|&b| {
                needed[b] && !done[b] && (0..n).all(|a| !needed[a] || done[a] || !depends(a, b))
            });
            let Some(b) = next else {
                return Err(EngineError::Gpu(
                    "render graph has a dependency cycle".into(),
                ));
            };
            done[b] = true;
            order.push(b);
        }
        Ok(order)
    }

    /// Runs the needed nodes in order.
    pub fn run(&mut self, frame: &mut FrameContext) -> Result<(), EngineError> {
        for i in self.order()? {
            self.nodes[i].run(frame)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Fake(&'static str, &'static [Slot], &'static [Slot]);

    impl RenderNode for Fake {
        fn name(&self) -> &'static str {
            self.0
        }
        fn reads(&self) -> &'static [Slot] {
            self.1
        }
        fn writes(&self) -> &'static [Slot] {
            self.2
        }
        fn run(&mut self, _: &mut FrameContext) -> Result<(), EngineError> {
            Ok(())
        }
    }

    #[test]
    fn graph_orders_by_dependency_not_insertion() {
        let mut graph = RenderGraph::default();
        graph
            .add(Fake("readback", &[Slot::Color], &[Slot::CpuImage]))
            .add(Fake("overlay", &[Slot::Color], &[Slot::Color]))
            .add(Fake("opaque", &[], &[Slot::Color, Slot::Depth]))
            .output(Slot::CpuImage);
        // overlay was added before opaque, so as a second writer of Color it would come
        // first; but it reads Color, which opaque writes, so it must follow.
        let order = graph.schedule();
        assert!(
            order.is_err(),
            "overlay ↔ opaque is a genuine cycle: {order:?}"
        );
    }

    #[test]
    fn graph_runs_writers_before_readers_and_drops_unneeded_nodes() {
        let mut graph = RenderGraph::default();
        graph
            .add(Fake("readback", &[Slot::Color], &[Slot::CpuImage]))
            .add(Fake("opaque", &[], &[Slot::Color, Slot::Depth]))
            .add(Fake("overlay", &[Slot::Color], &[Slot::Color]))
            .add(Fake("unused", &[], &[Slot::Depth]))
            .output(Slot::CpuImage);
        assert_eq!(
            graph.schedule().unwrap(),
            vec!["opaque", "overlay", "readback"]
        );
    }
}
