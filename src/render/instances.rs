//! Instanced drawing: per frame, the instance entries each draw reads, so objects that share a
//! mesh (and, in the lit passes, a material) are one instanced draw. An entry is (object, light
//! view); it is written with the object's transform (a light marker's transform is numbered
//! after the scene's objects) to the frame slot's instance buffer, which the vertex shaders read
//! as per-instance attributes (`shaders/include/instances.glsl`): the lit passes use the
//! transform, the shadow passes the view too (a layered draw covers every view of a light, each
//! entry one caster in one view that sees it).
//!
//! A frame's entries are all planned before recording (`FrameInstances`), then written to the
//! frame slot's buffer, which grows (to the next power of two) when they do not fit: safe
//! without deferring the old one, since `Frames::begin` waited for the slot's previous frame, and
//! the buffer is bound by this frame's commands after it is written.

use std::collections::HashMap;
use std::hash::Hash;
use std::sync::Arc;

use ash::vk;
use glam::{Mat4, Vec3};
use gpu_allocator::MemoryLocation;

use super::gpu_types::InstanceEntry;
use crate::scene::Scene;
use crate::vk::frame::{PerFrame, Slot};
use crate::vk::{Buffer, Device, Result};

/// Entries an instance buffer starts with; it grows to what frames need.
const INITIAL_ENTRIES: usize = 256;

/// Marker radius relative to the scene: small enough not to hide what the light shines on.
const MARKER_RADIUS_FRACTION: f32 = 0.012;

/// One instanced draw: `count` entries from `first` of the frame's instance list, all of the
/// mesh and material of object `object`; the whole mesh, or with `range` (first index, index
/// count) a run of its chunks (`chunks.rs`). `front_faces`: a shadow pass may cull the draw's
/// back faces (`shadow::Shadows::front_faces_cast`; the lit passes decide their culling apart).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Batch {
    pub object: usize,
    pub first: u32,
    pub count: u32,
    pub range: Option<(u32, u32)>,
    pub front_faces: bool,
}

/// A frame's instance entries, (object, view) each, in the order the draws read them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameInstances {
    pub entries: Vec<[u32; 2]>,
}

impl FrameInstances {
    /// Append `objects` (each with `view`) grouped by `key`: one batch per key, in the order the
    /// keys first appear, each batch's objects in their order. So a front-to-back list stays
    /// front to back between batches (a batch goes where its nearest object was) and within them.
    pub fn grouped<K: Hash + Eq>(&mut self, objects: &[(usize, u32)], key: impl Fn(usize) -> K) -> Vec<Batch> {
        let mut index: HashMap<K, usize> = HashMap::new();
        let mut groups: Vec<Vec<(usize, u32)>> = Vec::new();
        for &(object, view) in objects {
            let g = *index.entry(key(object)).or_insert_with(|| {
                groups.push(Vec::new());
                groups.len() - 1
            });
            groups[g].push((object, view));
        }
        groups.iter().map(|g| self.push(g)).collect()
    }

    /// Append `objects` as one batch each, in order (draws whose order matters: blending).
    pub fn each(&mut self, objects: &[(usize, u32)]) -> Vec<Batch> {
        objects.iter().map(|&e| self.push(&[e])).collect()
    }

    fn push(&mut self, group: &[(usize, u32)]) -> Batch {
        let first = self.entries.len() as u32;
        self.entries.extend(group.iter().map(|&(o, v)| [o as u32, v]));
        Batch { object: group[0].0, first, count: group.len() as u32, range: None, front_faces: false }
    }
}

/// The objects in `objects` with no light view, for the lit passes.
pub fn lit(objects: &[usize]) -> Vec<(usize, u32)> {
    objects.iter().map(|&o| (o, 0)).collect()
}

/// Object index of light `light`'s marker in the transforms buffer.
pub fn marker_object(scene: &Scene, light: usize) -> usize {
    scene.objects.len() + light
}

/// Every object's transform (then every light marker's), and one instance buffer per frame in
/// flight: each entry holds its object's transform and its light view, read by the vertex
/// shaders as per-instance attributes (`gpu_types::InstanceEntry`). On lavapipe a storage
/// buffer is read lane by lane, so the vertex shaders' reads of the transform and the entry
/// cost a loop per vertex batch; an instanced attribute is fetched once per instance
/// (docs/PERF.md, "Instance entries as vertex attributes").
pub struct Instances {
    transforms: Vec<[[f32; 4]; 4]>,
    slots: PerFrame<Buffer>,
}

impl Instances {
    /// Every object's transform, then one per light marker (a sphere of the marker size at the
    /// light; the identity for a directional light, which has none), and the instance buffers.
    pub fn new(device: &Arc<Device>, scene: &Scene, scene_radius: f32) -> Result<Self> {
        let size = (scene_radius * MARKER_RADIUS_FRACTION * 2.0).max(1e-6);
        let marker = |p: Vec3| Mat4::from_translation(p) * Mat4::from_scale(Vec3::splat(size));
        let transforms: Vec<[[f32; 4]; 4]> = scene
            .objects
            .iter()
            .map(|o| o.transform)
            .chain(scene.lights.iter().map(|l| l.position().map_or(Mat4::IDENTITY, marker)))
            .map(|m| m.to_cols_array_2d())
            .collect();
        let entry = std::mem::size_of::<InstanceEntry>();
        let slots = PerFrame::new(|slot| entries_buffer(device, slot.index(), entry * INITIAL_ENTRIES))?;
        Ok(Self { transforms, slots })
    }

    /// Write `frame`'s entries into slot `slot`'s buffer (growing it where they do not fit) and
    /// return the buffer, to bind at `gpu_types::INSTANCE_BINDING`.
    pub fn write(&mut self, device: &Arc<Device>, slot: Slot, frame: &FrameInstances) -> Result<vk::Buffer> {
        let entry = std::mem::size_of::<InstanceEntry>();
        let bytes = frame.entries.len() * entry;
        let buffer = &mut self.slots[slot];
        if bytes as u64 > buffer.size {
            *buffer = entries_buffer(device, slot.index(), bytes.next_power_of_two())?;
        }
        // Written in place (a frame of the 16383-cube grid has tens of thousands of entries).
        let mapped = &mut buffer.mapped_mut()?[..bytes];
        for (out, &[object, view]) in mapped.chunks_exact_mut(entry).zip(&frame.entries) {
            // Every entry's object is a scene object or a marker (`marker_object`); an index past
            // the transforms would be a planning bug, drawn at the identity rather than a panic.
            let model = self.transforms.get(object as usize).copied().unwrap_or(Mat4::IDENTITY.to_cols_array_2d());
            out.copy_from_slice(bytemuck::bytes_of(&InstanceEntry { model, view }));
        }
        Ok(buffer.raw)
    }

    /// Bytes each frame slot's instance buffer holds now (tests watch it grow).
    pub fn capacity(&self) -> Vec<u64> {
        self.slots.iter().map(|b| b.size).collect()
    }
}

fn entries_buffer(device: &Arc<Device>, slot: usize, bytes: usize) -> Result<Buffer> {
    Buffer::new(
        device,
        &format!("instances {slot}"),
        bytes as u64,
        vk::BufferUsageFlags::VERTEX_BUFFER,
        MemoryLocation::CpuToGpu,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    // If this fails, batching breaks the draw order it must keep, or loses or repeats an object:
    // keys grouped in the order they first appear, each group in its order, every entry once.
    #[test]
    fn grouping_keeps_first_appearance_order() {
        let mut frame = FrameInstances::default();
        let objects = lit(&[5, 1, 7, 2, 9, 3]);
        // Keys: 5 → a, 1 → b, 7 → a, 2 → c, 9 → b, 3 → a.
        let key = |o: usize| match o {
            5 | 7 | 3 => 'a',
            1 | 9 => 'b',
            _ => 'c',
        };
        let batches = frame.grouped(&objects, key);
        assert_eq!(
            batches,
            vec![
                Batch { object: 5, first: 0, count: 3, range: None, front_faces: false },
                Batch { object: 1, first: 3, count: 2, range: None, front_faces: false },
                Batch { object: 2, first: 5, count: 1, range: None, front_faces: false }
            ]
        );
        let order: Vec<u32> = frame.entries.iter().map(|e| e[0]).collect();
        assert_eq!(order, vec![5, 7, 3, 1, 9, 2]);
        let each = frame.each(&[(4, 2), (6, 3)]);
        assert_eq!(
            each,
            vec![
                Batch { object: 4, first: 6, count: 1, range: None, front_faces: false },
                Batch { object: 6, first: 7, count: 1, range: None, front_faces: false }
            ]
        );
        assert_eq!(&frame.entries[6..], &[[4, 2], [6, 3]]);
        assert!(frame.grouped(&[], |o| o).is_empty());
    }
}
