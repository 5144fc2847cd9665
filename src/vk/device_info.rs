//! Which device and driver produced a measurement, for every report that prints times: numbers
//! from different machines, or from a CPU rasteriser and a GPU, must never be mixed up.

use ash::vk;
use serde::Serialize;

use super::Context;

/// The device a context runs on, as reports print it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DeviceInfo {
    /// `VkPhysicalDeviceProperties::deviceName`, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
    pub name: String,
    /// "cpu", "discrete gpu", "integrated gpu", "virtual gpu" or "other".
    pub kind: &'static str,
    /// The Vulkan version the driver implements, "major.minor.patch".
    pub api_version: String,
    /// The driver's name and version text (`VkPhysicalDeviceDriverProperties`), e.g. "llvmpipe"
    /// and "Mesa 22.3.6 (LLVM 15.0.6)".
    pub driver: String,
    pub driver_info: String,
    /// `driverVersion` as the driver reports it (its encoding is the vendor's).
    pub driver_version: u32,
}

impl DeviceInfo {
    pub fn of(ctx: &Context) -> DeviceInfo {
        let mut driver = vk::PhysicalDeviceDriverProperties::default();
        let mut properties = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
        // SAFETY: the physical device belongs to this instance, and Vulkan 1.3 (which the
        // context requires) has vkGetPhysicalDeviceProperties2 and the driver properties.
        unsafe {
            ctx.instance
                .get_physical_device_properties2(ctx.physical_device, &mut properties)
        };
        let text = |name: Result<&std::ffi::CStr, _>| {
            name.map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        };
        let driver_name = text(driver.driver_name_as_c_str());
        let driver_info = text(driver.driver_info_as_c_str());
        let p = &ctx.properties;
        DeviceInfo {
            name: ctx.device_name.clone(),
            kind: match p.device_type {
                vk::PhysicalDeviceType::CPU => "cpu",
                vk::PhysicalDeviceType::DISCRETE_GPU => "discrete gpu",
                vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated gpu",
                vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual gpu",
                _ => "other",
            },
            api_version: format!(
                "{}.{}.{}",
                vk::api_version_major(p.api_version),
                vk::api_version_minor(p.api_version),
                vk::api_version_patch(p.api_version)
            ),
            driver: driver_name,
            driver_info,
            driver_version: p.driver_version,
        }
    }

    /// One line: "llvmpipe (LLVM 15.0.6, 256 bits), cpu, Vulkan 1.3.230, llvmpipe Mesa 22.3.6".
    pub fn summary(&self) -> String {
        format!(
            "{}, {}, Vulkan {}, {} {}",
            self.name, self.kind, self.api_version, self.driver, self.driver_info
        )
    }
}
