#pragma once
/// \file The whole PLC runtime in one include.
#include "firmware/alarms.hpp"
#include "firmware/iec.hpp"
#include "firmware/io_binding.hpp"
#include "firmware/process_image.hpp"
#include "firmware/step_chain.hpp"
#include "firmware/task.hpp"
