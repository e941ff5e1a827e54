// Everything of the Vulkan compute runtime (docs/runtime.md).
#pragma once

#include "dlsd/memory_plan.hpp"
#include "dlsd/runtime/buffer.hpp"
#include "dlsd/runtime/command.hpp"
#include "dlsd/runtime/context.hpp"
#include "dlsd/runtime/device.hpp"
#include "dlsd/runtime/kernel.hpp"
#include "dlsd/runtime/vk_check.hpp"
