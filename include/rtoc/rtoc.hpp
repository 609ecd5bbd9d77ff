#pragma once
/// \file
/// \brief Umbrella header: every rtoc component that needs no optional dependency.

#include "rtoc/core/checks.hpp"
#include "rtoc/core/dynamics.hpp"
#include "rtoc/core/integrator.hpp"
#include "rtoc/core/linalg.hpp"
#include "rtoc/core/manifold.hpp"
#include "rtoc/core/quaternion.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/core/version.hpp"
#include "rtoc/models/cartpole.hpp"
#include "rtoc/models/double_integrator.hpp"
#include "rtoc/models/quadrotor.hpp"
#include "rtoc/rt/fallback.hpp"
#include "rtoc/rt/latency_histogram.hpp"
#include "rtoc/rt/realtime.hpp"
