//! The Vulkan instance, device, queue and allocator, plus the debug-utils messenger that turns
//! every validation message into a counted error.

use std::ffi::{c_void, CStr, CString};
use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::{bail, Context as _, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// How to create a [`Context`].
#[derive(Clone, Debug, Default)]
pub struct ContextOptions {
    /// Enable the Khronos validation layer; every message it reports counts as an error.
    pub validation: bool,
    /// Also enable synchronization validation (slower; needs `validation`).
    pub sync_validation: bool,
    /// Device index or a substring of its name; `None` prefers a discrete GPU.
    pub device: Option<String>,
    /// Instance extensions a window surface needs (empty when headless).
    pub surface_extensions: Vec<*const std::ffi::c_char>,
}

impl ContextOptions {
    /// Validation on in debug builds, in tests, and whenever `PROBELIGHT_VALIDATION=1`;
    /// `PROBELIGHT_VALIDATION=0` turns it off.
    pub fn from_environment() -> Self {
        let validation = match std::env::var("PROBELIGHT_VALIDATION").as_deref() {
            Ok("0") => false,
            Ok(_) => true,
            Err(_) => cfg!(debug_assertions),
        };
        let sync_validation =
            validation && std::env::var("PROBELIGHT_SYNC_VALIDATION").as_deref() != Ok("0");
        ContextOptions {
            validation,
            sync_validation,
            device: std::env::var("PROBELIGHT_DEVICE").ok(),
            surface_extensions: Vec::new(),
        }
    }
}

struct DebugMessenger {
    loader: ash::ext::debug_utils::Instance,
    messenger: vk::DebugUtilsMessengerEXT,
    /// Keeps the counter the callback writes to alive as long as the messenger.
    _errors: Arc<AtomicU32>,
}

/// Everything the renderer needs from Vulkan, created once.
pub struct Context {
    pub entry: ash::Entry,
    pub instance: ash::Instance,
    pub physical_device: vk::PhysicalDevice,
    pub device: ash::Device,
    pub queue: vk::Queue,
    pub queue_family: u32,
    pub push_descriptor: ash::khr::push_descriptor::Device,
    pub debug_utils: Option<ash::ext::debug_utils::Device>,
    /// Whether pipeline-statistics queries are enabled (the device has them).
    pub pipeline_statistics: bool,
    /// `VK_EXT_calibrated_timestamps` where the device can read its timestamp clock on demand
    /// ([`Context::device_clock_now`]): what places GPU work on the CPU's timeline.
    calibrated_timestamps: Option<ash::ext::calibrated_timestamps::Device>,
    pub allocator: ManuallyDrop<Mutex<Allocator>>,
    pub properties: vk::PhysicalDeviceProperties,
    pub device_name: String,
    pub command_pool: vk::CommandPool,
    validation_errors: Arc<AtomicU32>,
    messenger: Option<DebugMessenger>,
}

unsafe extern "system" fn debug_callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    let message = if data.is_null() || (*data).p_message.is_null() {
        "(no message)".into()
    } else {
        CStr::from_ptr((*data).p_message).to_string_lossy()
    };
    if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR)
        || severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING)
    {
        log::error!("vulkan validation: {message}");
        let errors = &*(user as *const AtomicU32);
        errors.fetch_add(1, Ordering::SeqCst);
    } else {
        log::debug!("vulkan: {message}");
    }
    vk::FALSE
}

impl Context {
    pub fn new(options: &ContextOptions) -> Result<Self> {
        // SAFETY: loading the system Vulkan loader; it stays loaded for the Entry's lifetime.
        let entry = unsafe { ash::Entry::load() }
            .context("cannot load the Vulkan loader (libvulkan.so.1); run tools/setup.sh")?;
        let validation_errors = Arc::new(AtomicU32::new(0));

        let app_name = c"probelight";
        let app_info = vk::ApplicationInfo::default()
            .application_name(app_name)
            .engine_name(app_name)
            .api_version(vk::API_VERSION_1_3);

        let mut layers = Vec::new();
        let mut extensions = options.surface_extensions.clone();
        // Debug utils (object names, pass labels for RenderDoc and Nsight) whenever the loader
        // has them; the validation layer needs them for its messenger.
        let has_debug_utils = unsafe { entry.enumerate_instance_extension_properties(None)? }
            .iter()
            .any(|e| e.extension_name_as_c_str() == Ok(ash::ext::debug_utils::NAME));
        if has_debug_utils {
            extensions.push(ash::ext::debug_utils::NAME.as_ptr());
        }
        if options.validation {
            let available = unsafe { entry.enumerate_instance_layer_properties()? };
            let has_layer = available
                .iter()
                .any(|l| l.layer_name_as_c_str() == Ok(VALIDATION_LAYER));
            if !has_layer {
                bail!("the Vulkan validation layer VK_LAYER_KHRONOS_validation is not installed (package vulkan-validationlayers; run tools/setup.sh), or set PROBELIGHT_VALIDATION=0");
            }
            if !has_debug_utils {
                bail!("the Vulkan loader lacks VK_EXT_debug_utils, which validation messages need");
            }
            layers.push(VALIDATION_LAYER.as_ptr());
        }

        let enabled_features = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut validation_features =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&enabled_features);
        let mut messenger_info = vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(
                vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                    | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING,
            )
            .message_type(
                vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                    | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE
                    | vk::DebugUtilsMessageTypeFlagsEXT::GENERAL,
            )
            .pfn_user_callback(Some(debug_callback))
            .user_data(Arc::as_ptr(&validation_errors) as *mut c_void);

        let mut instance_info = vk::InstanceCreateInfo::default()
            .application_info(&app_info)
            .enabled_layer_names(&layers)
            .enabled_extension_names(&extensions);
        if options.validation {
            // Chained so that instance creation and destruction are validated too.
            instance_info = instance_info.push_next(&mut messenger_info);
            if options.sync_validation {
                instance_info = instance_info.push_next(&mut validation_features);
            }
        }
        let instance = unsafe { entry.create_instance(&instance_info, None) }
            .context("vkCreateInstance failed (is a Vulkan 1.3 driver installed?)")?;

        let messenger = if options.validation {
            let loader = ash::ext::debug_utils::Instance::new(&entry, &instance);
            let messenger = unsafe { loader.create_debug_utils_messenger(&messenger_info, None)? };
            Some(DebugMessenger {
                loader,
                messenger,
                _errors: validation_errors.clone(),
            })
        } else {
            None
        };

        let (physical_device, queue_family) =
            match pick_device(&instance, options.device.as_deref()) {
                Ok(picked) => picked,
                Err(e) => {
                    unsafe {
                        if let Some(m) = &messenger {
                            m.loader.destroy_debug_utils_messenger(m.messenger, None);
                        }
                        instance.destroy_instance(None);
                    }
                    return Err(e);
                }
            };
        let properties = unsafe { instance.get_physical_device_properties(physical_device) };
        let device_name = properties
            .device_name_as_c_str()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        log::info!("Vulkan device: {device_name}");

        let priorities = [1.0];
        let queue_infos = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family)
            .queue_priorities(&priorities)];
        let mut device_extensions = vec![ash::khr::push_descriptor::NAME.as_ptr()];
        if !options.surface_extensions.is_empty() {
            device_extensions.push(ash::khr::swapchain::NAME.as_ptr());
        }
        let calibrated = can_read_device_clock(&entry, &instance, physical_device);
        if calibrated {
            device_extensions.push(ash::ext::calibrated_timestamps::NAME.as_ptr());
        }
        let mut features13 = vk::PhysicalDeviceVulkan13Features::default()
            .dynamic_rendering(true)
            .synchronization2(true)
            .maintenance4(true)
            // GLSL `discard` compiles to OpDemoteToHelperInvocation for Vulkan 1.3 (the light
            // batches discard the samples of a flat supersampled pixel); required of every 1.3
            // device.
            .shader_demote_to_helper_invocation(true);
        let mut features12 = vk::PhysicalDeviceVulkan12Features::default()
            .shader_output_layer(true)
            .host_query_reset(true);
        let supported = unsafe { instance.get_physical_device_features(physical_device) };
        let pipeline_statistics = supported.pipeline_statistics_query == vk::TRUE;
        let features =
            vk::PhysicalDeviceFeatures::default().pipeline_statistics_query(pipeline_statistics);
        let device_info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_infos)
            .enabled_extension_names(&device_extensions)
            .enabled_features(&features)
            .push_next(&mut features12)
            .push_next(&mut features13);
        let device = unsafe { instance.create_device(physical_device, &device_info, None) }
            .with_context(|| format!("cannot create a Vulkan 1.3 device on {device_name} (needs dynamic rendering, synchronization2, shaderOutputLayer, VK_KHR_push_descriptor)"))?;
        let queue = unsafe { device.get_device_queue(queue_family, 0) };
        let push_descriptor = ash::khr::push_descriptor::Device::new(&instance, &device);
        let debug_utils =
            has_debug_utils.then(|| ash::ext::debug_utils::Device::new(&instance, &device));
        let calibrated_timestamps =
            calibrated.then(|| ash::ext::calibrated_timestamps::Device::new(&instance, &device));

        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        })?;
        let command_pool = unsafe {
            device.create_command_pool(
                &vk::CommandPoolCreateInfo::default()
                    .queue_family_index(queue_family)
                    .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
                None,
            )?
        };

        Ok(Context {
            entry,
            instance,
            physical_device,
            device,
            queue,
            queue_family,
            push_descriptor,
            debug_utils,
            pipeline_statistics,
            calibrated_timestamps,
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            properties,
            device_name,
            command_pool,
            validation_errors,
            messenger,
        })
    }

    /// Number of validation messages reported so far (0 when validation is off).
    pub fn validation_errors(&self) -> u32 {
        self.validation_errors.load(Ordering::SeqCst)
    }

    /// The counter behind [`Context::validation_errors`], which outlives the context: messages
    /// about objects left alive arrive while the device and instance are destroyed.
    pub fn validation_counter(&self) -> Arc<AtomicU32> {
        self.validation_errors.clone()
    }

    /// Bytes of device memory allocated through the allocator now (buffers, images, the
    /// frame's transients): what a soak watches for growth.
    pub fn device_memory_in_use(&self) -> u64 {
        self.allocator
            .lock()
            .map_or(0, |a| a.generate_report().total_allocated_bytes)
    }

    /// An error if the validation layer reported anything so far.
    pub fn check_validation(&self) -> Result<()> {
        match self.validation_errors() {
            0 => Ok(()),
            n => bail!("the Vulkan validation layer reported {n} message(s) (see the log above)"),
        }
    }

    pub fn validation_enabled(&self) -> bool {
        self.messenger.is_some()
    }

    /// Opens a labelled region of `cmd` (a pass, for RenderDoc and validation messages).
    pub fn begin_label(&self, cmd: vk::CommandBuffer, name: &str) {
        if let Some(debug) = &self.debug_utils {
            let name = std::ffi::CString::new(name).unwrap_or_default();
            let label = vk::DebugUtilsLabelEXT::default().label_name(&name);
            unsafe { debug.cmd_begin_debug_utils_label(cmd, &label) };
        }
    }

    /// Closes the region [`Context::begin_label`] opened.
    pub fn end_label(&self, cmd: vk::CommandBuffer) {
        if let Some(debug) = &self.debug_utils {
            unsafe { debug.cmd_end_debug_utils_label(cmd) };
        }
    }

    /// Names a Vulkan object for RenderDoc, Nsight and validation messages.
    pub fn set_name<H: vk::Handle>(&self, handle: H, name: &str) {
        if let Some(debug) = &self.debug_utils {
            if let Ok(name) = CString::new(name) {
                let info = vk::DebugUtilsObjectNameInfoEXT::default()
                    .object_handle(handle)
                    .object_name(&name);
                unsafe {
                    let _ = debug.set_debug_utils_object_name(&info);
                }
            }
        }
    }

    /// Records, submits and waits for a one-off command buffer (uploads, readbacks).
    pub fn run_commands<R>(&self, record: impl FnOnce(vk::CommandBuffer) -> R) -> Result<R> {
        let cmd = unsafe {
            self.device.allocate_command_buffers(
                &vk::CommandBufferAllocateInfo::default()
                    .command_pool(self.command_pool)
                    .level(vk::CommandBufferLevel::PRIMARY)
                    .command_buffer_count(1),
            )?[0]
        };
        let fence = unsafe {
            self.device
                .create_fence(&vk::FenceCreateInfo::default(), None)?
        };
        let result = (|| -> Result<R> {
            unsafe {
                self.device.begin_command_buffer(
                    cmd,
                    &vk::CommandBufferBeginInfo::default()
                        .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
                )?;
                let r = record(cmd);
                self.device.end_command_buffer(cmd)?;
                let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
                let submit = vk::SubmitInfo2::default().command_buffer_infos(&cmds);
                self.device
                    .queue_submit2(self.queue, &[submit], fence)
                    .context("vkQueueSubmit2 failed")?;
                self.device
                    .wait_for_fences(&[fence], true, u64::MAX)
                    .context("waiting for the GPU failed (device lost?)")?;
                Ok(r)
            }
        })();
        unsafe {
            self.device.destroy_fence(fence, None);
            self.device.free_command_buffers(self.command_pool, &[cmd]);
        }
        result
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        unsafe {
            let _ = self.device.device_wait_idle();
            self.device.destroy_command_pool(self.command_pool, None);
            ManuallyDrop::drop(&mut self.allocator);
            self.device.destroy_device(None);
            if let Some(m) = self.messenger.take() {
                m.loader.destroy_debug_utils_messenger(m.messenger, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}

/// Chooses the physical device: `selector` (an index or part of the name) if given, else the
/// first discrete GPU, else the first device with a graphics queue.
fn pick_device(
    instance: &ash::Instance,
    selector: Option<&str>,
) -> Result<(vk::PhysicalDevice, u32)> {
    let devices = unsafe { instance.enumerate_physical_devices()? };
    let mut candidates = Vec::new();
    for (index, &pd) in devices.iter().enumerate() {
        let props = unsafe { instance.get_physical_device_properties(pd) };
        let name = props
            .device_name_as_c_str()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
        let family = families.iter().position(|f| {
            f.queue_flags
                .contains(vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE)
        });
        let Some(family) = family else { continue };
        if props.api_version < vk::API_VERSION_1_3 {
            log::info!(
                "skipping {name}: Vulkan {} < 1.3",
                vk::api_version_minor(props.api_version)
            );
            continue;
        }
        candidates.push((index, name, props.device_type, pd, family as u32));
    }
    let chosen = match selector {
        Some(sel) => candidates
            .iter()
            .find(|c| sel.parse::<usize>().ok() == Some(c.0) || c.1.contains(sel)),
        None => candidates
            .iter()
            .find(|c| c.2 == vk::PhysicalDeviceType::DISCRETE_GPU)
            .or_else(|| candidates.first()),
    };
    match chosen {
        Some(c) => Ok((c.3, c.4)),
        None => {
            let names: Vec<_> = candidates
                .iter()
                .map(|c| format!("{}: {}", c.0, c.1))
                .collect();
            bail!(
                "no Vulkan 1.3 device{} (available: {})",
                selector
                    .map(|s| format!(" matches '{s}'"))
                    .unwrap_or_default(),
                if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                }
            )
        }
    }
}

/// Whether the device has `VK_EXT_calibrated_timestamps` with its own timestamp clock among the
/// calibrateable time domains.
fn can_read_device_clock(
    entry: &ash::Entry,
    instance: &ash::Instance,
    physical_device: vk::PhysicalDevice,
) -> bool {
    // SAFETY: the physical device belongs to `instance`; both calls only read properties.
    let extensions = unsafe { instance.enumerate_device_extension_properties(physical_device) }
        .unwrap_or_default();
    if !extensions
        .iter()
        .any(|e| e.extension_name_as_c_str() == Ok(ash::ext::calibrated_timestamps::NAME))
    {
        return false;
    }
    let loader = ash::ext::calibrated_timestamps::Instance::new(entry, instance);
    unsafe { loader.get_physical_device_calibrateable_time_domains(physical_device) }
        .is_ok_and(|domains| domains.contains(&vk::TimeDomainEXT::DEVICE))
}

impl Context {
    /// The device's timestamp clock now (the clock of `vkCmdWriteTimestamp2`, in ticks of
    /// `timestamp_period` ns) and the reading's maximum deviation in ns; `None` without
    /// `VK_EXT_calibrated_timestamps`.
    pub fn device_clock_now(&self) -> Option<(u64, u64)> {
        let calibrated = self.calibrated_timestamps.as_ref()?;
        let info =
            [vk::CalibratedTimestampInfoEXT::default().time_domain(vk::TimeDomainEXT::DEVICE)];
        // SAFETY: the extension was enabled on this device with the DEVICE time domain.
        let (stamps, deviation) = unsafe { calibrated.get_calibrated_timestamps(&info) }.ok()?;
        stamps.first().map(|&now| (now, deviation))
    }
}
