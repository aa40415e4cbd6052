#include "occlusion/occlusion.h"

#include <embree3/rtcore.h>

#include <mutex>
#include <stdexcept>
#include <string>

namespace flashcov {

namespace {

// Debian's Embree is built with ray masks: a ray with mask 0 silently hits nothing.
constexpr unsigned kAllMask = 0xFFFFFFFFu;
constexpr std::size_t kStreamChunk = 256;  // rays per rtcOccluded1M call (stack buffer)

}  // namespace

struct RayScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  mutable std::mutex error_mutex;
  std::string errors;  // recorded by the callback, never thrown across C

  static void OnError(void* user, RTCError code, const char* message) {
    auto* self = static_cast<Impl*>(user);
    std::lock_guard<std::mutex> lock(self->error_mutex);
    if (!self->errors.empty()) self->errors += "; ";
    self->errors += "embree error " + std::to_string(static_cast<int>(code)) + ": " +
                    (message ? message : "");
  }
};

RayScene::RayScene(const float* vertices, std::size_t vertex_count, const std::uint32_t* triangles,
                   std::size_t triangle_count, const RaySceneOptions& options)
    : impl_(std::make_unique<Impl>()), triangle_count_(triangle_count) {
  const std::string config =
      options.threads > 0 ? "threads=" + std::to_string(options.threads) : std::string();
  impl_->device = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (!impl_->device) throw std::runtime_error("cannot create the Embree device");
  rtcSetDeviceErrorFunction(impl_->device, &Impl::OnError, impl_.get());

  impl_->scene = rtcNewScene(impl_->device);
  rtcSetSceneFlags(impl_->scene, options.robust ? RTC_SCENE_FLAG_ROBUST : RTC_SCENE_FLAG_NONE);
  const RTCBuildQuality quality = options.quality == BuildQuality::kLow    ? RTC_BUILD_QUALITY_LOW
                                  : options.quality == BuildQuality::kHigh ? RTC_BUILD_QUALITY_HIGH
                                                                           : RTC_BUILD_QUALITY_MEDIUM;
  rtcSetSceneBuildQuality(impl_->scene, quality);

  RTCGeometry geom = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetGeometryBuildQuality(geom, quality);
  rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, vertices, 0,
                             3 * sizeof(float), vertex_count);
  rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, triangles, 0,
                             3 * sizeof(std::uint32_t), triangle_count);
  rtcSetGeometryMask(geom, kAllMask);
  rtcCommitGeometry(geom);
  rtcAttachGeometry(impl_->scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(impl_->scene);
  if (!impl_->errors.empty()) {
    const std::string e = impl_->errors;
    rtcReleaseScene(impl_->scene);
    rtcReleaseDevice(impl_->device);
    impl_->scene = nullptr;
    impl_->device = nullptr;
    throw std::runtime_error("building the ray-tracing scene failed: " + e);
  }
}

RayScene::~RayScene() {
  if (impl_->scene) rtcReleaseScene(impl_->scene);
  if (impl_->device) rtcReleaseDevice(impl_->device);
}

std::string RayScene::errors() const {
  std::lock_guard<std::mutex> lock(impl_->error_mutex);
  return impl_->errors;
}

namespace {

inline void FillRay(RTCRay& r, const float* org, const float* dir, float tfar) {
  r.org_x = org[0], r.org_y = org[1], r.org_z = org[2];
  r.dir_x = dir[0], r.dir_y = dir[1], r.dir_z = dir[2];
  r.tnear = 0.0f;
  r.tfar = tfar;
  r.time = 0.0f;
  r.mask = kAllMask;
  r.id = 0;
  r.flags = 0;
}

}  // namespace

void RayScene::Occluded(const Segment* segments, std::size_t count, std::uint8_t* occluded) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  RTCRay rays[kStreamChunk];
  for (std::size_t start = 0; start < count; start += kStreamChunk) {
    const std::size_t n = std::min(kStreamChunk, count - start);
    for (std::size_t i = 0; i < n; ++i) {
      const Segment& s = segments[start + i];
      FillRay(rays[i], s.org, s.dir, s.tfar);
    }
    rtcOccluded1M(impl_->scene, &context, rays, static_cast<unsigned>(n), sizeof(RTCRay));
    // Embree sets tfar to -inf for an occluded ray.
    for (std::size_t i = 0; i < n; ++i) occluded[start + i] = rays[i].tfar < 0.0f ? 1 : 0;
  }
}

void RayScene::OccludedSingle(const Segment* segments, std::size_t count,
                              std::uint8_t* occluded) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  for (std::size_t i = 0; i < count; ++i) {
    RTCRay r;
    FillRay(r, segments[i].org, segments[i].dir, segments[i].tfar);
    rtcOccluded1(impl_->scene, &context, &r);
    occluded[i] = r.tfar < 0.0f ? 1 : 0;
  }
}

void RayScene::Intersect(const Ray* rays, std::size_t count, Hit* hits) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  for (std::size_t i = 0; i < count; ++i) {
    RTCRayHit rh;
    FillRay(rh.ray, rays[i].org, rays[i].dir, rays[i].tfar);
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(impl_->scene, &context, &rh);
    Hit& h = hits[i];
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
      h = Hit{};
      continue;
    }
    h.t = rh.ray.tfar;
    h.prim = rh.hit.primID;
    h.u = rh.hit.u;
    h.v = rh.hit.v;
    h.ng[0] = rh.hit.Ng_x, h.ng[1] = rh.hit.Ng_y, h.ng[2] = rh.hit.Ng_z;
  }
}

}  // namespace flashcov
