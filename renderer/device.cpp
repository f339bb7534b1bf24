// Instance without surfaces, a device picker that ranks device types but never excludes CPU devices
// (lavapipe), and an explicit override by index or name (after Filament's selectPhysicalDevice).
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <vector>

#include "renderer/vk_util.h"

namespace prosody::render {
namespace {

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

VKAPI_ATTR VkBool32 VKAPI_CALL debugCallback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                             VkDebugUtilsMessageTypeFlagsEXT, const VkDebugUtilsMessengerCallbackDataEXT* data,
                                             void* user) {
  if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
    auto* ctx = static_cast<Context*>(user);
    ++ctx->validationMessages;
    std::fprintf(stderr, "prosody: vulkan validation: %s\n", data->pMessage);
  }
  return VK_FALSE;
}

std::string typeName(VkPhysicalDeviceType type) {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
    default: return "other";
  }
}

int typeRank(VkPhysicalDeviceType type) {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 4;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 3;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return 1;
    default: return 0;
  }
}

int graphicsQueueFamily(VkPhysicalDevice pd) {
  uint32_t count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &count, nullptr);
  std::vector<VkQueueFamilyProperties> families(count);
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &count, families.data());
  for (uint32_t i = 0; i < count; ++i) {
    if (families[i].queueFlags & VK_QUEUE_GRAPHICS_BIT) return static_cast<int>(i);
  }
  return -1;
}

bool supportsRequiredFeatures(VkPhysicalDevice pd) {
  VkPhysicalDeviceVulkan13Features f13{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
  VkPhysicalDeviceFeatures2 f{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  f.pNext = &f13;
  vkGetPhysicalDeviceFeatures2(pd, &f);
  return f13.dynamicRendering && f13.synchronization2 && f13.maintenance4;
}

struct Candidate {
  VkPhysicalDevice handle;
  DeviceInfo info;
  int rank;
  int queueFamily;
};

std::vector<Candidate> candidates(VkInstance instance) {
  uint32_t count = 0;
  VK_CHECK(vkEnumeratePhysicalDevices(instance, &count, nullptr));
  std::vector<VkPhysicalDevice> devices(count);
  VK_CHECK(vkEnumeratePhysicalDevices(instance, &count, devices.data()));
  std::vector<Candidate> out;
  for (uint32_t i = 0; i < count; ++i) {
    VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
    VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
    props.pNext = &driver;
    vkGetPhysicalDeviceProperties2(devices[i], &props);
    const int family = graphicsQueueFamily(devices[i]);
    if (props.properties.apiVersion < VK_API_VERSION_1_3 || family < 0 || !supportsRequiredFeatures(devices[i])) continue;
    DeviceInfo info{i, props.properties.deviceName, typeName(props.properties.deviceType),
                    std::string(driver.driverName) + " " + driver.driverInfo, props.properties.apiVersion};
    out.push_back({devices[i], info, typeRank(props.properties.deviceType), family});
  }
  return out;
}

bool layerAvailable(const char* name) {
  uint32_t count = 0;
  vkEnumerateInstanceLayerProperties(&count, nullptr);
  std::vector<VkLayerProperties> layers(count);
  vkEnumerateInstanceLayerProperties(&count, layers.data());
  return std::any_of(layers.begin(), layers.end(), [&](const VkLayerProperties& l) { return std::strcmp(l.layerName, name) == 0; });
}

VkInstance createInstance(bool validation) {
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "prosody";
  app.pEngineName = "prosody";
  app.apiVersion = VK_API_VERSION_1_3;
  std::vector<const char*> layers, extensions;
  if (validation) {
    if (!layerAvailable(kValidationLayer))
      throw RenderError("validation requested but VK_LAYER_KHRONOS_validation is not installed "
                        "(Debian: apt-get install vulkan-validationlayers)", false);
    layers.push_back(kValidationLayer);
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  }
  VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  info.pApplicationInfo = &app;
  info.enabledLayerCount = static_cast<uint32_t>(layers.size());
  info.ppEnabledLayerNames = layers.data();
  info.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  info.ppEnabledExtensionNames = extensions.data();
  VkInstance instance = VK_NULL_HANDLE;
  VK_CHECK(vkCreateInstance(&info, nullptr, &instance));
  return instance;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

const Candidate& pick(const std::vector<Candidate>& list, const std::string& wanted) {
  if (list.empty()) throw RenderError("no Vulkan 1.3 device with graphics, dynamic rendering, synchronization2 and maintenance4 "
                                      "(install mesa-vulkan-drivers for lavapipe)", false);
  if (!wanted.empty()) {
    const bool numeric = std::all_of(wanted.begin(), wanted.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
    for (const Candidate& c : list) {
      if (numeric ? std::to_string(c.info.index) == wanted : lower(c.info.name).find(lower(wanted)) != std::string::npos)
        return c;
    }
    std::string names;
    for (const Candidate& c : list) names += (names.empty() ? "" : ", ") + std::to_string(c.info.index) + ": " + c.info.name;
    throw RenderError("no Vulkan device matches '" + wanted + "' (available: " + names + ")", false);
  }
  return *std::max_element(list.begin(), list.end(), [](const Candidate& a, const Candidate& b) { return a.rank < b.rank; });
}

}  // namespace

std::vector<DeviceInfo> listDevices() {
  VkInstance instance = createInstance(false);
  std::vector<DeviceInfo> out;
  try {
    for (const Candidate& c : candidates(instance)) out.push_back(c.info);
  } catch (...) {
    vkDestroyInstance(instance, nullptr);
    throw;
  }
  vkDestroyInstance(instance, nullptr);
  return out;
}

void createContext(Context& ctx, const RendererOptions& options) {
  ctx.instance = createInstance(options.validation);
  if (options.validation) {
    VkDebugUtilsMessengerCreateInfoEXT info{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    info.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    info.pfnUserCallback = debugCallback;
    info.pUserData = &ctx;
    auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(ctx.instance, "vkCreateDebugUtilsMessengerEXT"));
    if (create) VK_CHECK(create(ctx.instance, &info, nullptr, &ctx.messenger));
  }

  const std::vector<Candidate> list = candidates(ctx.instance);
  const Candidate& chosen = pick(list, options.device);
  ctx.physicalDevice = chosen.handle;
  ctx.info = chosen.info;
  ctx.queueFamily = static_cast<uint32_t>(chosen.queueFamily);
  vkGetPhysicalDeviceMemoryProperties(ctx.physicalDevice, &ctx.memoryProperties);

  const float priority = 1.0f;
  VkDeviceQueueCreateInfo queue{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  queue.queueFamilyIndex = ctx.queueFamily;
  queue.queueCount = 1;
  queue.pQueuePriorities = &priority;
  VkPhysicalDeviceVulkan13Features f13{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
  f13.dynamicRendering = VK_TRUE;
  f13.synchronization2 = VK_TRUE;
  f13.maintenance4 = VK_TRUE;  // SPIR-V 1.6 compute shaders (glslang for Vulkan 1.3) declare their size with LocalSizeId
  VkDeviceCreateInfo info{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  info.pNext = &f13;
  info.queueCreateInfoCount = 1;
  info.pQueueCreateInfos = &queue;
  VK_CHECK(vkCreateDevice(ctx.physicalDevice, &info, nullptr, &ctx.device));
  vkGetDeviceQueue(ctx.device, ctx.queueFamily, 0, &ctx.queue);

  VkCommandPoolCreateInfo pool{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pool.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pool.queueFamilyIndex = ctx.queueFamily;
  VK_CHECK(vkCreateCommandPool(ctx.device, &pool, nullptr, &ctx.commandPool));
}

void destroyContext(Context& ctx) {
  if (ctx.commandPool) vkDestroyCommandPool(ctx.device, ctx.commandPool, nullptr);
  if (ctx.device) vkDestroyDevice(ctx.device, nullptr);
  if (ctx.messenger) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(ctx.instance, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(ctx.instance, ctx.messenger, nullptr);
  }
  if (ctx.instance) vkDestroyInstance(ctx.instance, nullptr);
  ctx.commandPool = VK_NULL_HANDLE;
  ctx.device = VK_NULL_HANDLE;
  ctx.messenger = VK_NULL_HANDLE;
  ctx.instance = VK_NULL_HANDLE;
}

}  // namespace prosody::render
