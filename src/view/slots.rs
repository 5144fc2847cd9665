//! Frames in flight: the window records and submits frame N+1 while the GPU still renders frame
//! N. Each of the [`FRAMES_IN_FLIGHT`] slots has its own command buffer, fence, acquire
//! semaphore and [`Executor`] (transient images and timestamp queries), and its own copy of the
//! scene's frame data (`SceneGpu::use_frame_copy`); a slot is reused once its fence says its
//! last frame completed. Each swapchain image has a semaphore that its frame signals and its
//! presentation waits for.

use anyhow::{Context as _, Result};
use ash::vk;

use crate::vk::{Context, Executor, FrameTimings, FRAMES_IN_FLIGHT};

pub struct FrameSlot {
    pub cmd: vk::CommandBuffer,
    /// Signalled when the slot's last frame completed (created signalled).
    pub done: vk::Fence,
    /// Signalled by the swapchain when the acquired image may be written.
    pub acquired: vk::Semaphore,
    pub executor: Executor,
}

pub struct FrameSlots {
    slots: Vec<FrameSlot>,
    /// The slot the next frame uses.
    next: usize,
    /// One per swapchain image: its frame is rendered, it may be presented.
    rendered: Vec<vk::Semaphore>,
}

impl FrameSlots {
    pub fn new(ctx: &Context) -> Result<Self> {
        let mut slots = FrameSlots {
            slots: Vec::new(),
            next: 0,
            rendered: Vec::new(),
        };
        for _ in 0..FRAMES_IN_FLIGHT {
            if let Err(e) = slots.add_slot(ctx) {
                slots.destroy(ctx);
                return Err(e);
            }
        }
        Ok(slots)
    }

    fn add_slot(&mut self, ctx: &Context) -> Result<()> {
        unsafe {
            let cmd = ctx.device.allocate_command_buffers(
                &vk::CommandBufferAllocateInfo::default()
                    .command_pool(ctx.command_pool)
                    .level(vk::CommandBufferLevel::PRIMARY)
                    .command_buffer_count(1),
            )?[0];
            let done = match ctx.device.create_fence(
                &vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED),
                None,
            ) {
                Ok(fence) => fence,
                Err(e) => {
                    ctx.device.free_command_buffers(ctx.command_pool, &[cmd]);
                    return Err(e.into());
                }
            };
            let acquired = match ctx
                .device
                .create_semaphore(&vk::SemaphoreCreateInfo::default(), None)
            {
                Ok(semaphore) => semaphore,
                Err(e) => {
                    ctx.device.destroy_fence(done, None);
                    ctx.device.free_command_buffers(ctx.command_pool, &[cmd]);
                    return Err(e.into());
                }
            };
            self.slots.push(FrameSlot {
                cmd,
                done,
                acquired,
                executor: Executor::new(),
            });
        }
        Ok(())
    }

    /// Waits until the next slot's last frame completed and hands the slot out, with that
    /// frame's times (`None` for a slot not used yet). `Executor::submit` resets the slot's
    /// fence when it queues the slot's next frame.
    pub fn next_slot(&mut self, ctx: &Context) -> Result<(usize, Option<FrameTimings>)> {
        let index = self.next;
        self.next = (self.next + 1) % self.slots.len();
        let slot = &mut self.slots[index];
        unsafe {
            ctx.device
                .wait_for_fences(&[slot.done], true, u64::MAX)
                .context("waiting for a frame in flight (device lost?)")?;
        }
        Ok((index, slot.executor.completed(ctx)))
    }

    /// The times of the frames in flight that have completed by now, oldest first, without
    /// waiting: the overlay shows a frame's pass times once it is done, not only once its slot
    /// is reused two frames later.
    pub fn collect_completed(&mut self, ctx: &Context) -> Result<Vec<FrameTimings>> {
        let count = self.slots.len();
        let mut times = Vec::new();
        // From the oldest submission on; one queue completes them in order.
        for k in 0..count {
            let slot = &mut self.slots[(self.next + k) % count];
            let done = unsafe { ctx.device.get_fence_status(slot.done) }
                .context("polling a frame in flight (device lost?)")?;
            if !done {
                break;
            }
            times.extend(slot.executor.completed(ctx));
        }
        Ok(times)
    }

    pub fn slot(&mut self, index: usize) -> &mut FrameSlot {
        &mut self.slots[index]
    }

    /// Waits for every frame in flight and returns their times, oldest first.
    pub fn finish(&mut self, ctx: &Context) -> Result<Vec<FrameTimings>> {
        let mut times = Vec::new();
        for _ in 0..self.slots.len() {
            if let (_, Some(t)) = self.next_slot(ctx)? {
                times.push(t);
            }
        }
        Ok(times)
    }

    /// The semaphore swapchain image `image` is presented after, for a swapchain of `images`.
    pub fn rendered(&mut self, ctx: &Context, image: u32, images: usize) -> Result<vk::Semaphore> {
        while self.rendered.len() < images {
            let semaphore = unsafe {
                ctx.device
                    .create_semaphore(&vk::SemaphoreCreateInfo::default(), None)?
            };
            self.rendered.push(semaphore);
        }
        Ok(self.rendered[image as usize])
    }

    /// Waits for the device, then destroys everything.
    pub fn destroy(&mut self, ctx: &Context) {
        unsafe {
            let _ = ctx.device.device_wait_idle();
            for mut slot in self.slots.drain(..) {
                slot.executor.destroy(ctx);
                ctx.device.destroy_semaphore(slot.acquired, None);
                ctx.device.destroy_fence(slot.done, None);
                ctx.device
                    .free_command_buffers(ctx.command_pool, &[slot.cmd]);
            }
            for semaphore in self.rendered.drain(..) {
                ctx.device.destroy_semaphore(semaphore, None);
            }
        }
    }
}
