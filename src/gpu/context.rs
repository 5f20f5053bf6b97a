//! The headless Vulkan context: loader, instance, optional validation messenger,
//! device, queue, allocator and command pool, torn down in reverse order.

use super::{GpuError, VkCall};
use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use std::ffi::{c_void, CStr};
use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// What `lumel devices` shows of one physical device.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DeviceInfo {
    /// Position in the loader's enumeration (what `--device INDEX` means).
    pub index: usize,
    /// The device's name.
    pub name: String,
    /// "discrete", "integrated", "virtual", "cpu" or "other".
    pub device_type: &'static str,
    /// Driver name and info (VkPhysicalDeviceDriverProperties).
    pub driver: String,
    /// Supported Vulkan version, "major.minor.patch".
    pub api_version: String,
    /// Largest 2D image side.
    pub max_image_dimension_2d: u32,
    /// Largest storage-buffer descriptor range in bytes.
    pub max_storage_buffer_range: u32,
    /// Largest push-constant block in bytes (at least 128 on every device).
    pub max_push_constants_size: u32,
    /// Whether the chosen queue family writes timestamps.
    pub timestamps: bool,
    /// Nanoseconds per timestamp tick.
    pub timestamp_period: f32,
    /// Valid bits of the queue family's timestamps.
    pub timestamp_valid_bits: u32,
    /// The queue family with graphics and compute, if any.
    pub queue_family: Option<u32>,
    /// pipelineCacheUUID: names the on-disk pipeline cache.
    #[serde(skip)]
    pub pipeline_cache_uuid: [u8; 16],
}

impl DeviceInfo {
    /// The pipelineCacheUUID in hex: what names this device and driver build's files
    /// in the cache folder (its pipeline cache, `auto`'s calibration).
    pub fn cache_key(&self) -> String {
        self.pipeline_cache_uuid
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    }

    fn rank(&self) -> u32 {
        match self.device_type {
            "discrete" => 0,
            "integrated" => 1,
            "virtual" => 2,
            "cpu" => 3,
            _ => 4,
        }
    }

    /// One line for listings.
    pub fn line(&self) -> String {
        format!(
            "{}: {} ({}, driver {}, Vulkan {}, maxImageDimension2D {}, timestamps {})",
            self.index,
            self.name,
            self.device_type,
            self.driver,
            self.api_version,
            self.max_image_dimension_2d,
            if self.timestamps { "yes" } else { "no" }
        )
    }
}

/// Counts validation messages of warning or error severity.
#[derive(Debug, Default)]
struct MessageCounter {
    warnings_and_errors: AtomicU64,
}

/// Owns every long-lived Vulkan object of a bake. Resources borrow it, so they are
/// dropped before it; its own `Drop` waits for the device and then destroys in reverse
/// order of creation.
pub struct Context {
    /// The instance's functions (a copy of the owner's handle; never destroyed here).
    pub instance: ash::Instance,
    /// Whether VK_EXT_memory_budget is enabled (see [`Context::device_memory`]).
    memory_budget: bool,
    /// The chosen physical device.
    pub physical: vk::PhysicalDevice,
    /// Its description.
    pub info: DeviceInfo,
    /// Its memory properties.
    pub memory: vk::PhysicalDeviceMemoryProperties,
    /// The logical device.
    pub device: ash::Device,
    /// The graphics+compute queue.
    pub queue: vk::Queue,
    /// The memory allocator; dropped before the device.
    allocator: ManuallyDrop<Mutex<Allocator>>,
    /// The command pool for the queue's family.
    pub command_pool: vk::CommandPool,
    /// Pipelines are built through this cache, loaded from and saved to disk.
    pub pipeline_cache: vk::PipelineCache,
    /// Where the cache lives, and how many bytes were loaded from it.
    cache_file: Option<(std::path::PathBuf, usize)>,
    /// The loader, instance and messenger; declared last, so dropped after `Drop for
    /// Context` has destroyed the device.
    owner: InstanceOwner,
}

/// The loader, the instance and the validation messenger, destroyed in reverse order
/// when dropped: the first step of [`Context::new`], and what a failure in a later
/// step leaves to clean up by itself.
struct InstanceOwner {
    /// Kept alive for as long as the instance.
    _entry: ash::Entry,
    instance: ash::Instance,
    /// Debug-utils instance functions and the messenger, when validation is on.
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    /// The counter the messenger writes to; boxed so its address is stable.
    counter: Box<MessageCounter>,
    /// Whether the validation layer is active.
    validation: bool,
}

impl Drop for InstanceOwner {
    fn drop(&mut self) {
        // SAFETY: every object created from the instance (the device and its children)
        // has been destroyed by then: the Context destroys them in its own Drop, which
        // runs before its fields are dropped, and the steps of `Context::new` destroy
        // what they made before returning an error.
        unsafe {
            if let Some((du, m)) = self.debug.take() {
                du.destroy_debug_utils_messenger(m, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}

impl InstanceOwner {
    /// Loads Vulkan and creates the instance; with `validate`, the Khronos validation
    /// layer and a messenger counting its warnings and errors, when the layer is there.
    fn new(validate: bool) -> Result<InstanceOwner, GpuError> {
        let entry = load_entry()?;
        let validation = validate && validation_layer_installed(&entry)?;
        let layers = if validation {
            vec![VALIDATION_LAYER.as_ptr()]
        } else {
            Vec::new()
        };
        let instance = create_instance(&entry, &layers, validation)?;
        let mut owner = InstanceOwner {
            _entry: entry,
            instance,
            debug: None,
            counter: Box::new(MessageCounter::default()),
            validation,
        };
        if validation {
            owner.debug = Some(owner.messenger()?);
        }
        Ok(owner)
    }

    fn messenger(
        &self,
    ) -> Result<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT), GpuError> {
        let du = ash::ext::debug_utils::Instance::new(&self._entry, &self.instance);
        let info = vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(
                vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                    | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
            )
            .message_type(
                vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                    | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                    | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
            )
            .pfn_user_callback(Some(on_message))
            .user_data(&*self.counter as *const MessageCounter as *mut c_void);
        // SAFETY: the counter is boxed in the owner, which destroys the messenger
        // before the box is freed.
        let m = unsafe { du.create_debug_utils_messenger(&info, None) }
            .call("vkCreateDebugUtilsMessengerEXT")?;
        Ok((du, m))
    }
}

fn validation_layer_installed(entry: &ash::Entry) -> Result<bool, GpuError> {
    // SAFETY: plain enumeration through a loaded entry.
    let available = unsafe { entry.enumerate_instance_layer_properties() }
        .call("vkEnumerateInstanceLayerProperties")?;
    let found = available
        .iter()
        .any(|l| l.layer_name_as_c_str().is_ok_and(|n| n == VALIDATION_LAYER));
    if !found {
        eprintln!("warning: --validate: the Vulkan validation layer is not installed (apt-get install vulkan-validationlayers)");
    }
    Ok(found)
}

/// The physical device `wanted` names (or the best one), its description, checked
/// for what the bake needs.
fn pick_adapter(
    instance: &ash::Instance,
    wanted: Option<&str>,
) -> Result<(vk::PhysicalDevice, DeviceInfo), GpuError> {
    // SAFETY: valid instance.
    let pds =
        unsafe { instance.enumerate_physical_devices() }.call("vkEnumeratePhysicalDevices")?;
    let infos: Vec<DeviceInfo> = pds
        .iter()
        .enumerate()
        .map(|(i, &pd)| describe(instance, i, pd))
        .collect();
    let chosen = choose(&infos, wanted)?;
    let (physical, info) = (pds[chosen], infos[chosen].clone());
    // The light pass counts every fragment with a storage-buffer atomic.
    // SAFETY: valid physical device.
    let supported = unsafe { instance.get_physical_device_features(physical) };
    if supported.fragment_stores_and_atomics == vk::FALSE {
        return Err(GpuError::Unsupported {
            device: info.name.clone(),
            what: "fragmentStoresAndAtomics (the light pass counts fragments)".into(),
        });
    }
    Ok((physical, info))
}

/// The logical device with one graphics+compute queue of `family`, and whether
/// VK_EXT_memory_budget was enabled on it.
fn create_device(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
    family: u32,
) -> Result<(ash::Device, bool), GpuError> {
    let priorities = [1.0f32];
    let queues = [vk::DeviceQueueCreateInfo::default()
        .queue_family_index(family)
        .queue_priorities(&priorities)];
    let features = vk::PhysicalDeviceFeatures::default().fragment_stores_and_atomics(true);
    let memory_budget = has_memory_budget(instance, physical);
    let extensions = if memory_budget {
        vec![ash::ext::memory_budget::NAME.as_ptr()]
    } else {
        Vec::new()
    };
    let device_info = vk::DeviceCreateInfo::default()
        .queue_create_infos(&queues)
        .enabled_features(&features)
        .enabled_extension_names(&extensions);
    // SAFETY: `physical` belongs to `instance`; the create info points at locals.
    let device =
        unsafe { instance.create_device(physical, &device_info, None) }.call("vkCreateDevice")?;
    Ok((device, memory_budget))
}

unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: `user` is the `MessageCounter` boxed in the Context, which outlives the
    // messenger; `data` is valid for the duration of the callback per the spec.
    let counter = unsafe { &*(user as *const MessageCounter) };
    let message = unsafe {
        data.as_ref()
            .and_then(|d| d.message_as_c_str())
            .map(|m| m.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let serious = severity.intersects(
        vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
            | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
    );
    if serious {
        counter.warnings_and_errors.fetch_add(1, Ordering::Relaxed);
        eprintln!("vulkan validation {severity:?}: {message}");
    }
    vk::FALSE
}

fn load_entry() -> Result<ash::Entry, GpuError> {
    // SAFETY: loading the system's Vulkan loader library; nothing else is assumed.
    unsafe { ash::Entry::load() }.map_err(|e| GpuError::NoLoader(e.to_string()))
}

/// Whether `pd` offers VK_EXT_memory_budget (and Vulkan 1.1, whose
/// vkGetPhysicalDeviceMemoryProperties2 reads it). Lavapipe 22.3 does not.
fn has_memory_budget(instance: &ash::Instance, pd: vk::PhysicalDevice) -> bool {
    // SAFETY: valid physical device of `instance`.
    let props = unsafe { instance.get_physical_device_properties(pd) };
    if props.api_version < vk::API_VERSION_1_1 {
        return false;
    }
    // SAFETY: as above.
    unsafe { instance.enumerate_device_extension_properties(pd) }
        .unwrap_or_default()
        .iter()
        .any(|e| {
            e.extension_name_as_c_str()
                .is_ok_and(|n| n == ash::ext::memory_budget::NAME)
        })
}

fn create_instance(
    entry: &ash::Entry,
    layers: &[*const i8],
    debug: bool,
) -> Result<ash::Instance, GpuError> {
    let app = vk::ApplicationInfo::default()
        .application_name(c"lumel")
        .engine_name(c"lumel")
        .api_version(vk::API_VERSION_1_2);
    let mut extensions = Vec::new();
    if debug {
        extensions.push(ash::ext::debug_utils::NAME.as_ptr());
    }
    let info = vk::InstanceCreateInfo::default()
        .application_info(&app)
        .enabled_layer_names(layers)
        .enabled_extension_names(&extensions);
    // SAFETY: all pointers in `info` refer to locals that outlive the call.
    match unsafe { entry.create_instance(&info, None) } {
        Err(vk::Result::ERROR_INCOMPATIBLE_DRIVER) => Err(GpuError::NoDevice),
        r => r.call("vkCreateInstance"),
    }
}

fn describe(instance: &ash::Instance, index: usize, pd: vk::PhysicalDevice) -> DeviceInfo {
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
    // SAFETY: `pd` comes from this instance; the chain holds a driver-properties struct.
    unsafe { instance.get_physical_device_properties2(pd, &mut props2) };
    let props = props2.properties;
    // SAFETY: as above.
    let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
    let want = vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE;
    let family = families.iter().position(|f| f.queue_flags.contains(want));
    let valid_bits = family
        .map(|f| families[f].timestamp_valid_bits)
        .unwrap_or(0);
    let v = props.api_version;
    let cstr = |s: &[i8]| -> String {
        let bytes: Vec<u8> = s
            .iter()
            .take_while(|&&c| c != 0)
            .map(|&c| c as u8)
            .collect();
        String::from_utf8_lossy(&bytes).into_owned()
    };
    let driver_name = cstr(&driver.driver_name);
    let driver_info = cstr(&driver.driver_info);
    DeviceInfo {
        index,
        name: cstr(&props.device_name),
        device_type: match props.device_type {
            vk::PhysicalDeviceType::DISCRETE_GPU => "discrete",
            vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated",
            vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual",
            vk::PhysicalDeviceType::CPU => "cpu",
            _ => "other",
        },
        driver: if driver_info.is_empty() {
            driver_name
        } else {
            format!("{driver_name} {driver_info}")
        },
        api_version: format!(
            "{}.{}.{}",
            vk::api_version_major(v),
            vk::api_version_minor(v),
            vk::api_version_patch(v)
        ),
        max_image_dimension_2d: props.limits.max_image_dimension2_d,
        max_storage_buffer_range: props.limits.max_storage_buffer_range,
        max_push_constants_size: props.limits.max_push_constants_size,
        timestamps: props.limits.timestamp_compute_and_graphics == vk::TRUE && valid_bits > 0,
        timestamp_period: props.limits.timestamp_period,
        timestamp_valid_bits: valid_bits,
        queue_family: family.map(|f| f as u32),
        pipeline_cache_uuid: props.pipeline_cache_uuid,
    }
}

/// Lists every Vulkan device the loader sees, without creating a logical device.
pub fn list_devices() -> Result<Vec<DeviceInfo>, GpuError> {
    let entry = load_entry()?;
    let instance = create_instance(&entry, &[], false)?;
    // SAFETY: the instance is valid and destroyed right after use.
    let result = unsafe { instance.enumerate_physical_devices() }
        .call("vkEnumeratePhysicalDevices")
        .map(|pds| {
            pds.iter()
                .enumerate()
                .map(|(i, &pd)| describe(&instance, i, pd))
                .collect()
        });
    // SAFETY: no objects created from the instance remain.
    unsafe { instance.destroy_instance(None) };
    result
}

fn choose(infos: &[DeviceInfo], wanted: Option<&str>) -> Result<usize, GpuError> {
    let usable: Vec<&DeviceInfo> = infos.iter().filter(|d| d.queue_family.is_some()).collect();
    if usable.is_empty() {
        return Err(GpuError::NoDevice);
    }
    match wanted {
        Some(w) => {
            let found = match w.parse::<usize>() {
                Ok(i) => usable.iter().find(|d| d.index == i),
                Err(_) => {
                    let lw = w.to_lowercase();
                    usable.iter().find(|d| d.name.to_lowercase().contains(&lw))
                }
            };
            found
                .map(|d| d.index)
                .ok_or_else(|| GpuError::NoSuchDevice {
                    wanted: w.to_string(),
                    list: infos
                        .iter()
                        .map(|d| format!("  {}", d.line()))
                        .collect::<Vec<_>>()
                        .join("\n"),
                })
        }
        None => Ok(usable
            .iter()
            .min_by_key(|d| (d.rank(), d.index))
            .map(|d| d.index)
            .expect("non-empty")),
    }
}

impl Context {
    /// The size of the largest device-local memory heap.
    pub fn device_local_heap(&self) -> Option<u64> {
        let m = &self.memory;
        m.memory_heaps[..m.memory_heap_count as usize]
            .iter()
            .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
            .map(|h| h.size)
            .max()
    }

    /// What this process may still allocate on the device: with VK_EXT_memory_budget,
    /// the largest device-local heap's budget less what the process already uses
    /// there (the budget counts other processes' use, the heap size does not); else
    /// that heap's size.
    pub fn device_memory(&self) -> Option<MemoryLimit> {
        if !self.memory_budget {
            return self.device_local_heap().map(|bytes| MemoryLimit {
                bytes,
                source: "the device-local heap's size; the device has no VK_EXT_memory_budget",
            });
        }
        let mut budget = vk::PhysicalDeviceMemoryBudgetPropertiesEXT::default();
        let mut props = vk::PhysicalDeviceMemoryProperties2::default().push_next(&mut budget);
        // SAFETY: the extension is enabled on this device (checked at creation) and
        // `props` chains a structure it defines.
        unsafe {
            self.instance
                .get_physical_device_memory_properties2(self.physical, &mut props)
        };
        let heaps = props.memory_properties;
        (0..heaps.memory_heap_count as usize)
            .filter(|&i| {
                heaps.memory_heaps[i]
                    .flags
                    .contains(vk::MemoryHeapFlags::DEVICE_LOCAL)
            })
            .map(|i| budget.heap_budget[i].saturating_sub(budget.heap_usage[i]))
            .max()
            .map(|bytes| MemoryLimit {
                bytes,
                source: "VK_EXT_memory_budget",
            })
    }
}

impl Context {
    /// Starts Vulkan headless on the device `wanted` names (index or part of the name),
    /// else the best one: discrete > integrated > virtual > CPU. With `validate`, the
    /// Khronos validation layer and a messenger are enabled when the layer is installed.
    pub fn new(wanted: Option<&str>, validate: bool) -> Result<Context, GpuError> {
        let owner = InstanceOwner::new(validate)?;
        let (physical, info) = pick_adapter(&owner.instance, wanted)?;
        super::host_memory::keep_freed_memory(info.device_type);
        let family = info
            .queue_family
            .expect("chosen devices have a queue family");
        let (device, memory_budget) = create_device(&owner.instance, physical, family)?;
        // SAFETY: family index was used to create the device with one queue.
        let queue = unsafe { device.get_device_queue(family, 0) };
        // SAFETY: valid physical device.
        let memory = unsafe {
            owner
                .instance
                .get_physical_device_memory_properties(physical)
        };
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: owner.instance.clone(),
            device: device.clone(),
            physical_device: physical,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        })
        .map_err(|source| {
            // SAFETY: the device has no child objects yet; the owner then destroys
            // the instance as it drops.
            unsafe { device.destroy_device(None) };
            GpuError::Alloc {
                what: "the allocator".into(),
                source,
            }
        })?;
        let mut ctx = Context {
            instance: owner.instance.clone(),
            memory_budget,
            physical,
            info,
            memory,
            device,
            queue,
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            command_pool: vk::CommandPool::null(),
            pipeline_cache: vk::PipelineCache::null(),
            cache_file: None,
            owner,
        };
        // From here on a failure drops the Context, whose Drop tears down what exists.
        ctx.create_pool_and_cache(family)?;
        Ok(ctx)
    }

    fn create_pool_and_cache(&mut self, family: u32) -> Result<(), GpuError> {
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(family)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        // SAFETY: valid device.
        self.command_pool = unsafe { self.device.create_command_pool(&pool_info, None) }
            .call("vkCreateCommandPool")?;
        let uuid = self.info.pipeline_cache_uuid;
        let path = super::pipeline_cache::path_for(&self.info.cache_key());
        let initial = path
            .as_deref()
            .map(|p| super::pipeline_cache::load(p, &uuid))
            .unwrap_or_default();
        self.pipeline_cache =
            super::pipeline_cache::create(&self.device, &initial).call("vkCreatePipelineCache")?;
        self.cache_file = path.map(|p| (p, initial.len()));
        Ok(())
    }

    /// Whether the validation layer is active.
    pub fn validation(&self) -> bool {
        self.owner.validation
    }

    /// Validation messages of warning or error severity so far.
    pub fn validation_messages(&self) -> u64 {
        self.owner
            .counter
            .warnings_and_errors
            .load(Ordering::Relaxed)
    }

    /// The allocator, locked.
    pub(crate) fn allocator(&self) -> std::sync::MutexGuard<'_, Allocator> {
        // A poisoned lock only means another thread panicked mid-allocation; the
        // allocator's own state is still consistent for freeing.
        self.allocator.lock().unwrap_or_else(|p| p.into_inner())
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        // SAFETY: every resource borrowing the context has been dropped (the borrow
        // checker ensures it); wait for the device, then destroy in reverse order.
        unsafe {
            let _ = self.device.device_wait_idle();
            if self.pipeline_cache != vk::PipelineCache::null() {
                if let Some((path, loaded)) = &self.cache_file {
                    super::pipeline_cache::save(&self.device, self.pipeline_cache, path, *loaded);
                }
                self.device
                    .destroy_pipeline_cache(self.pipeline_cache, None);
            }
            if self.command_pool != vk::CommandPool::null() {
                self.device.destroy_command_pool(self.command_pool, None);
            }
            ManuallyDrop::drop(&mut self.allocator);
            self.device.destroy_device(None);
        }
        // `owner` drops next, destroying the messenger and the instance.
    }
}

/// Bytes a bake may allocate, and what said so (here: VK_EXT_memory_budget or the
/// largest device-local heap; bake/memory.rs uses it for the host's limits too).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MemoryLimit {
    /// Bytes.
    pub bytes: u64,
    /// What said so.
    pub source: &'static str,
}
