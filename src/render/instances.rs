//! Instanced drawing: every object's transform (and every light marker's) in one storage buffer,
//! uploaded once, and per frame the instance entries each draw reads, so objects that share a
//! mesh (and, in the lit passes, a material) are one instanced draw. An entry is (object, light
//! view): the vertex shaders read `instances[gl_InstanceIndex]` (`shaders/include/instances.glsl`),
//! the lit passes use the object, the shadow passes the view too (a layered draw covers every
//! view of a light, each entry one caster in one view that sees it).
//!
//! A frame's entries are all planned before recording (`FrameInstances`), then written to the
//! frame slot's buffer, which grows (to the next power of two) when they do not fit: safe
//! without deferring the old one, since `Frames::begin` waited for the slot's previous frame, and
//! the slot's set is rewritten before this frame's commands bind it.

use std::collections::HashMap;
use std::hash::Hash;
use std::sync::Arc;

use ash::vk;
use glam::{Mat4, Vec3};
use gpu_allocator::MemoryLocation;

use super::constants::{BINDING_INSTANCES, BINDING_OBJECTS};
use crate::scene::Scene;
use crate::vk::descriptors::{DescriptorPool, DescriptorSetLayout, binding, write_buffer};
use crate::vk::frame::{FRAMES_IN_FLIGHT, PerFrame, Slot};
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

/// The transforms buffer, the set layout, and one instance buffer and set per frame in flight.
pub struct Instances {
    slots: PerFrame<(vk::DescriptorSet, Buffer)>,
    _objects: Buffer,
    _pool: DescriptorPool,
    pub layout: DescriptorSetLayout,
}

impl Instances {
    /// Upload every object's transform, then one per light marker (a sphere of the marker size
    /// at the light; the identity for a directional light, which has none), and make the sets.
    pub fn new(device: &Arc<Device>, scene: &Scene, scene_radius: f32) -> Result<Self> {
        let size = (scene_radius * MARKER_RADIUS_FRACTION * 2.0).max(1e-6);
        let marker = |p: Vec3| Mat4::from_translation(p) * Mat4::from_scale(Vec3::splat(size));
        let mut transforms: Vec<[[f32; 4]; 4]> = scene
            .objects
            .iter()
            .map(|o| o.transform)
            .chain(scene.lights.iter().map(|l| l.position().map_or(Mat4::IDENTITY, marker)))
            .map(|m| m.to_cols_array_2d())
            .collect();
        // A buffer cannot be empty (nor a copy of zero bytes): an empty scene gets one unused entry.
        if transforms.is_empty() {
            transforms.push(Mat4::IDENTITY.to_cols_array_2d());
        }
        let objects = crate::vk::commands::upload_buffer(
            device,
            "object transforms",
            bytemuck::cast_slice(&transforms),
            vk::BufferUsageFlags::STORAGE_BUFFER,
        )?;
        let vertex = vk::ShaderStageFlags::VERTEX;
        let layout = DescriptorSetLayout::new(
            device,
            &[
                binding(BINDING_OBJECTS, vk::DescriptorType::STORAGE_BUFFER, vertex),
                binding(BINDING_INSTANCES, vk::DescriptorType::STORAGE_BUFFER, vertex),
            ],
        )?;
        let n = FRAMES_IN_FLIGHT as u32;
        let pool = DescriptorPool::new(
            device,
            n,
            &[vk::DescriptorPoolSize { ty: vk::DescriptorType::STORAGE_BUFFER, descriptor_count: 2 * n }],
        )?;
        let sets = pool.allocate(&[layout.raw; FRAMES_IN_FLIGHT])?;
        let slots = PerFrame::new(|slot| {
            let set = sets[slot.index()];
            let buffer = entries_buffer(device, slot.index(), 8 * INITIAL_ENTRIES)?;
            write_buffer(device, set, BINDING_OBJECTS, vk::DescriptorType::STORAGE_BUFFER, objects.raw);
            write_buffer(device, set, BINDING_INSTANCES, vk::DescriptorType::STORAGE_BUFFER, buffer.raw);
            Ok::<_, crate::vk::Error>((set, buffer))
        })?;
        Ok(Self { slots, _objects: objects, _pool: pool, layout })
    }

    /// Write `frame`'s entries into slot `slot`'s buffer (growing it where they do not fit) and
    /// return the slot's set, to bind at `SET_INSTANCES`.
    pub fn write(&mut self, device: &Arc<Device>, slot: Slot, frame: &FrameInstances) -> Result<vk::DescriptorSet> {
        let (set, buffer) = &mut self.slots[slot];
        let bytes: &[u8] = bytemuck::cast_slice(&frame.entries);
        if bytes.len() as u64 > buffer.size {
            *buffer = entries_buffer(device, slot.index(), bytes.len().next_power_of_two())?;
            write_buffer(device, *set, BINDING_INSTANCES, vk::DescriptorType::STORAGE_BUFFER, buffer.raw);
        }
        if !bytes.is_empty() {
            buffer.write(0, bytes)?;
        }
        Ok(*set)
    }
}

impl Instances {
    /// Bytes each frame slot's instance buffer holds now (tests watch it grow).
    pub fn capacity(&self) -> Vec<u64> {
        self.slots.iter().map(|(_, b)| b.size).collect()
    }
}

fn entries_buffer(device: &Arc<Device>, slot: usize, bytes: usize) -> Result<Buffer> {
    Buffer::new(
        device,
        &format!("instances {slot}"),
        bytes as u64,
        vk::BufferUsageFlags::STORAGE_BUFFER,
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
