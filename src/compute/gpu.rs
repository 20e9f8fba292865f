//! The GPU backend: the WGSL kernels of `shaders/` through wgpu (Vulkan, Metal, DX12; lavapipe in CI).
//!
//! The frame's work per octree level is one `fit_accumulate` dispatch over all its cells (chunked,
//! one workgroup per chunk), a CPU solve of the 8x8 systems (canonical f64, shared with the CPU path),
//! and one `octree_check` dispatch over all its vertices; the delta coder's candidate depths are one
//! `delta_check` dispatch. Every value the kernels produce is an exact integer, so the bitstream is
//! identical to the CPU path's. Buffers are kept and grown across frames.

use std::time::Instant;

use wgpu::util::DeviceExt;

use crate::api::error::{Error, Result};
use crate::compute::backend::{Backend, StageTimes};
use crate::compute::kernels::fit_accumulate::SUMS;
use crate::compute::kernels::CellGeom;

/// Shader sources: `common.wgsl` prepended to each kernel.
pub const COMMON_WGSL: &str = include_str!("../../shaders/common.wgsl");
pub const FIT_ACCUMULATE_WGSL: &str = include_str!("../../shaders/fit_accumulate.wgsl");
pub const OCTREE_CHECK_WGSL: &str = include_str!("../../shaders/octree_check.wgsl");
pub const DELTA_CHECK_WGSL: &str = include_str!("../../shaders/delta_check.wgsl");

/// The full source of one kernel as compiled.
pub fn kernel_source(kernel: &str) -> String {
    format!("{COMMON_WGSL}\n{kernel}")
}

/// Vertices per `fit_accumulate` workgroup.
pub const CHUNK: u32 = 256;
const WORKGROUP: u32 = 64;
const MAX_GROUPS_X: u32 = 65535;

/// Keep in sync with `struct Chunk` in fit_accumulate.wgsl.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Chunk {
    pub cell: u32,
    pub start: u32,
    pub len: u32,
    pub pad: u32,
}

/// Keep in sync with `struct Params` in octree_check.wgsl.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct CheckParams {
    pub r2: u32,
    pub slots: u32,
    pub pad: [u32; 2],
}

/// Keep in sync with `struct Params` in delta_check.wgsl.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct DeltaParams {
    pub min: [i32; 4],
    pub range: [u32; 4],
    pub r2: u32,
    pub n: u32,
    pub pad: [u32; 2],
}

/// A storage buffer that grows as needed and is reused across dispatches.
struct Buf {
    buf: Option<wgpu::Buffer>,
    usage: wgpu::BufferUsages,
    label: &'static str,
}

impl Buf {
    fn new(label: &'static str, usage: wgpu::BufferUsages) -> Self {
        Buf { buf: None, usage, label }
    }
    fn ensure(&mut self, dev: &wgpu::Device, size: u64) -> &wgpu::Buffer {
        let size = size.max(16).next_multiple_of(16);
        if self.buf.as_ref().is_none_or(|b| b.size() < size) {
            let cap = size.next_power_of_two();
            self.buf = Some(dev.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size: cap,
                usage: self.usage,
                mapped_at_creation: false,
            }));
        }
        self.buf.as_ref().unwrap()
    }
    fn write(&mut self, dev: &wgpu::Device, q: &wgpu::Queue, data: &[u8]) -> wgpu::Buffer {
        let b = self.ensure(dev, data.len() as u64).clone();
        if !data.is_empty() {
            q.write_buffer(&b, 0, data);
        }
        b
    }
}

/// The compiled kernels on one device, usable one dispatch at a time (parity tests call these).
pub struct GpuKernels {
    device: wgpu::Device,
    queue: wgpu::Queue,
    adapter: String,
    software: bool,
    fit: wgpu::ComputePipeline,
    check: wgpu::ComputePipeline,
    delta: wgpu::ComputePipeline,
    prev: Buf,
    orig: Buf,
    order: Buf,
    cells: Buf,
    chunks: Buf,
    sums: Buf,
    slot_cell: Buf,
    vectors: Buf,
    pred: Buf,
    fail: Buf,
    staging: Buf,
    frame_len: usize,
}

fn groups(n: u32, per: u32) -> (u32, u32) {
    let g = n.div_ceil(per).max(1);
    if g <= MAX_GROUPS_X {
        (g, 1)
    } else {
        (MAX_GROUPS_X, g.div_ceil(MAX_GROUPS_X))
    }
}

impl GpuKernels {
    /// Finds an adapter (any kind, including software ones such as lavapipe) and compiles the kernels.
    pub fn new() -> Result<Self> {
        // Mesa's device-select layer tries to reach a Wayland compositor and complains on stderr when
        // there is none (headless machines, CI); it has nothing to select there.
        if std::env::var_os("XDG_RUNTIME_DIR").is_none() && std::env::var_os("NODEVICE_SELECT").is_none() {
            std::env::set_var("NODEVICE_SELECT", "1");
        }
        // Compute only: the primary backends (Vulkan, Metal, DX12), so no GL/EGL display probing;
        // WGPU_BACKEND overrides.
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        desc.backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY);
        let instance = wgpu::Instance::new(desc);
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        }))
        .map_err(|e| Error::Device(format!("no GPU adapter found: {e}")))?;
        let info = adapter.get_info();
        let mut limits = wgpu::Limits::default();
        let al = adapter.limits();
        limits.max_storage_buffer_binding_size = al.max_storage_buffer_binding_size;
        limits.max_buffer_size = al.max_buffer_size;
        limits.max_storage_buffers_per_shader_stage = limits.max_storage_buffers_per_shader_stage.max(8);
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("hymesh"),
            required_limits: limits,
            ..Default::default()
        }))
        .map_err(|e| Error::Device(format!("{}: cannot open device: {e}", info.name)))?;
        let make = |src: &str, label: &str| {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(kernel_source(src).into()),
            });
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(label),
                layout: None,
                module: &module,
                entry_point: Some("main"),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        use wgpu::BufferUsages as U;
        let st = U::STORAGE | U::COPY_DST | U::COPY_SRC;
        Ok(GpuKernels {
            fit: make(FIT_ACCUMULATE_WGSL, "fit_accumulate"),
            check: make(OCTREE_CHECK_WGSL, "octree_check"),
            delta: make(DELTA_CHECK_WGSL, "delta_check"),
            adapter: format!("{} ({:?}, {:?})", info.name, info.device_type, info.backend),
            software: info.device_type == wgpu::DeviceType::Cpu,
            device,
            queue,
            prev: Buf::new("prev", st),
            orig: Buf::new("orig", st),
            order: Buf::new("order", st),
            cells: Buf::new("cells", st),
            chunks: Buf::new("chunks", st),
            sums: Buf::new("sums", st),
            slot_cell: Buf::new("slot_cell", st),
            vectors: Buf::new("vectors", st),
            pred: Buf::new("pred", st),
            fail: Buf::new("fail", st),
            staging: Buf::new("staging", U::MAP_READ | U::COPY_DST),
            frame_len: 0,
        })
    }

    /// True for a software rasterizer (lavapipe, llvmpipe, WARP): it runs the kernels on the same
    /// cores as the CPU path, and slower.
    pub fn is_software(&self) -> bool {
        self.software
    }

    /// The adapter's name, type and backend.
    pub fn adapter(&self) -> &str {
        &self.adapter
    }

    /// Uploads one frame's previous reconstruction and snapped originals.
    pub fn upload_frame(&mut self, prev: &[[i32; 3]], orig: &[[i32; 3]]) {
        self.prev.write(&self.device, &self.queue, bytemuck::cast_slice(prev));
        self.orig.write(&self.device, &self.queue, bytemuck::cast_slice(orig));
        self.frame_len = prev.len();
    }

    fn bind(&self, pipeline: &wgpu::ComputePipeline, bufs: &[&wgpu::Buffer]) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = bufs
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry { binding: i as u32, resource: b.as_entire_binding() })
            .collect();
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &pipeline.get_bind_group_layout(0),
            entries: &entries,
        })
    }

    fn run(
        &mut self,
        pipeline: &wgpu::ComputePipeline,
        bg: &wgpu::BindGroup,
        g: (u32, u32),
        read: &[(&wgpu::Buffer, u64)],
    ) -> Vec<Vec<u8>> {
        let total: u64 = read.iter().map(|r| r.1.next_multiple_of(16)).sum();
        let staging = self.staging.ensure(&self.device, total).clone();
        let mut enc = self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: None, timestamp_writes: None });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, bg, &[]);
            pass.dispatch_workgroups(g.0, g.1, 1);
        }
        let mut off = 0;
        for (b, len) in read {
            let l = len.next_multiple_of(4);
            if l > 0 {
                enc.copy_buffer_to_buffer(b, 0, &staging, off, l);
            }
            off += len.next_multiple_of(16);
        }
        self.queue.submit([enc.finish()]);
        staging.map_async(wgpu::MapMode::Read, 0..total.max(16), |_| {});
        let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
        let mut out = Vec::new();
        {
            let view = staging.get_mapped_range(0..total.max(16)).expect("mapped staging buffer");
            let mut off = 0usize;
            for (_, len) in read {
                out.push(view[off..off + *len as usize].to_vec());
                off += len.next_multiple_of(16) as usize;
            }
        }
        staging.unmap();
        out
    }

    /// `fit_accumulate` over all `cells` of a level: the 64 exact sums of each cell.
    pub fn fit_accumulate(&mut self, cells: &[CellGeom], order: &[u32]) -> Vec<[i64; SUMS]> {
        let mut chunks = Vec::new();
        for (ci, c) in cells.iter().enumerate() {
            let mut s = 0;
            while s < c.len {
                let len = CHUNK.min(c.len - s);
                chunks.push(Chunk { cell: ci as u32, start: c.start + s, len, pad: 0 });
                s += len;
            }
        }
        let (d, q) = (&self.device, &self.queue);
        let ob = self.order.write(d, q, bytemuck::cast_slice(order));
        let cb = self.cells.write(d, q, bytemuck::cast_slice(cells));
        let chb = self.chunks.write(d, q, bytemuck::cast_slice(&chunks));
        let nbytes = (chunks.len() * SUMS * 8) as u64;
        let sb = self.sums.ensure(d, nbytes).clone();
        // arrayLength(&chunks) must be the real count: bind exactly the used range.
        let chunk_bytes = (chunks.len() * std::mem::size_of::<Chunk>()) as u64;
        let prev = self.prev.buf.clone().expect("frame uploaded");
        let orig = self.orig.buf.clone().expect("frame uploaded");
        let entries = [
            wgpu::BindGroupEntry { binding: 0, resource: prev.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 1, resource: orig.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 2, resource: ob.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 3, resource: cb.as_entire_binding() },
            wgpu::BindGroupEntry {
                binding: 4,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &chb,
                    offset: 0,
                    size: std::num::NonZeroU64::new(chunk_bytes.max(16)),
                }),
            },
            wgpu::BindGroupEntry { binding: 5, resource: sb.as_entire_binding() },
        ];
        let bg = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("fit_accumulate"),
            layout: &self.fit.get_bind_group_layout(0),
            entries: &entries,
        });
        let fit = self.fit.clone();
        let raw = self.run(&fit, &bg, groups(chunks.len() as u32, 1), &[(&sb, nbytes)]);
        // Copied words, not a cast: the read-back bytes carry no alignment guarantee.
        let words: Vec<u32> = raw[0].chunks_exact(4).map(|c| u32::from_le_bytes(c.try_into().unwrap())).collect();
        let mut out = vec![[0i64; SUMS]; cells.len()];
        for (i, ch) in chunks.iter().enumerate() {
            let acc = &mut out[ch.cell as usize];
            for t in 0..SUMS {
                let lo = words[(i * SUMS + t) * 2] as u64;
                let hi = words[(i * SUMS + t) * 2 + 1] as u64;
                acc[t] = acc[t].wrapping_add(((hi << 32) | lo) as i64);
            }
        }
        out
    }

    /// `octree_check` over all vertices of a level: predictions (in `order`'s arrangement) and
    /// per-cell pass flags.
    pub fn octree_check(
        &mut self,
        cells: &[CellGeom],
        vectors: &[[[i32; 3]; 8]],
        order: &[u32],
        r2: u32,
    ) -> (Vec<[i32; 3]>, Vec<bool>) {
        self.octree_check_inner(cells, vectors, order, r2, true)
    }

    /// As [`GpuKernels::octree_check`], reading back only the per-cell flags (what the encoder needs).
    pub fn octree_check_flags(
        &mut self,
        cells: &[CellGeom],
        vectors: &[[[i32; 3]; 8]],
        order: &[u32],
        r2: u32,
    ) -> Vec<bool> {
        self.octree_check_inner(cells, vectors, order, r2, false).1
    }

    fn octree_check_inner(
        &mut self,
        cells: &[CellGeom],
        vectors: &[[[i32; 3]; 8]],
        order: &[u32],
        r2: u32,
        with_pred: bool,
    ) -> (Vec<[i32; 3]>, Vec<bool>) {
        let mut slot_cell = vec![0u32; order.len()];
        for (ci, c) in cells.iter().enumerate() {
            slot_cell[c.start as usize..(c.start + c.len) as usize].fill(ci as u32);
        }
        let (d, q) = (&self.device, &self.queue);
        let ob = self.order.write(d, q, bytemuck::cast_slice(order));
        let cb = self.cells.write(d, q, bytemuck::cast_slice(cells));
        let sb = self.slot_cell.write(d, q, bytemuck::cast_slice(&slot_cell));
        let vb = self.vectors.write(d, q, bytemuck::cast_slice(vectors));
        let pb = self.pred.ensure(d, (order.len() * 12) as u64).clone();
        let fb = self.fail.write(d, q, &vec![0u8; cells.len() * 4]);
        let params = CheckParams { r2, slots: order.len() as u32, pad: [0; 2] };
        let ub = self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("check params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let prev = self.prev.buf.clone().expect("frame uploaded");
        let orig = self.orig.buf.clone().expect("frame uploaded");
        let check = self.check.clone();
        let bg = self.bind(&check, &[&prev, &orig, &ob, &cb, &sb, &vb, &ub, &pb, &fb]);
        let g = groups(order.len() as u32, WORKGROUP);
        let pred_bytes = if with_pred { (order.len() * 12) as u64 } else { 0 };
        let raw = self.run(&check, &bg, g, &[(&fb, (cells.len() * 4) as u64), (&pb, pred_bytes)]);
        let ok = raw[0].chunks_exact(4).map(|c| c == [0, 0, 0, 0]).collect();
        // Copied words, not a cast: the read-back bytes carry no alignment guarantee.
        let pred: Vec<[i32; 3]> = raw[1]
            .chunks_exact(12)
            .map(|c| std::array::from_fn(|a| i32::from_le_bytes(c[a * 4..a * 4 + 4].try_into().unwrap())))
            .collect();
        (pred, ok)
    }

    /// `delta_check` over the uploaded frame: the failure mask of the candidate bit depths.
    pub fn delta_check(&mut self, min: [i32; 3], range: [u32; 3], r2: u32) -> u32 {
        let params = DeltaParams {
            min: [min[0], min[1], min[2], 0],
            range: [range[0], range[1], range[2], 0],
            r2,
            n: self.frame_len as u32,
            pad: [0; 2],
        };
        let ub = self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("delta params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let fb = self.fail.write(&self.device, &self.queue, &[0u8; 16]);
        let prev = self.prev.buf.clone().expect("frame uploaded");
        let orig = self.orig.buf.clone().expect("frame uploaded");
        let delta = self.delta.clone();
        let bg = self.bind(&delta, &[&prev, &orig, &ub, &fb]);
        let raw = self.run(&delta, &bg, groups(self.frame_len as u32, WORKGROUP), &[(&fb, 4)]);
        u32::from_le_bytes(raw[0][..4].try_into().unwrap())
    }
}

/// [`Backend`] on the GPU.
pub struct GpuBackend {
    k: GpuKernels,
    times: StageTimes,
}

impl GpuBackend {
    pub fn new() -> Result<Self> {
        Ok(GpuBackend { k: GpuKernels::new()?, times: StageTimes::default() })
    }

    /// See [`GpuKernels::is_software`].
    pub fn is_software(&self) -> bool {
        self.k.is_software()
    }
}

impl Backend for GpuBackend {
    fn concurrent_trials(&self) -> bool {
        false
    }

    fn name(&self) -> String {
        format!("gpu: {}", self.k.adapter())
    }

    fn begin_frame(&mut self, prev: &[[i32; 3]], orig: &[[i32; 3]]) {
        let t = Instant::now();
        self.k.upload_frame(prev, orig);
        self.times.transfer += t.elapsed().as_secs_f64();
    }

    fn fit_level(
        &mut self,
        cells: &[CellGeom],
        order: &[u32],
        _prev: &[[i32; 3]],
        _orig: &[[i32; 3]],
    ) -> Vec<[i64; SUMS]> {
        let t = Instant::now();
        let r = self.k.fit_accumulate(cells, order);
        self.times.fit += t.elapsed().as_secs_f64();
        r
    }

    fn check_level(
        &mut self,
        cells: &[CellGeom],
        vectors: &[[[i32; 3]; 8]],
        order: &[u32],
        _prev: &[[i32; 3]],
        _orig: &[[i32; 3]],
        r2: u32,
    ) -> Vec<bool> {
        let t = Instant::now();
        let r = self.k.octree_check_flags(cells, vectors, order, r2);
        self.times.check += t.elapsed().as_secs_f64();
        r
    }

    fn delta_check(&mut self, _prev: &[[i32; 3]], _orig: &[[i32; 3]], min: [i32; 3], range: [u32; 3], r2: u32) -> u32 {
        let t = Instant::now();
        let r = self.k.delta_check(min, range, r2);
        self.times.check += t.elapsed().as_secs_f64();
        r
    }

    fn times(&self) -> StageTimes {
        self.times
    }

    fn add_times(&mut self, t: StageTimes) {
        self.times += t;
    }
}
