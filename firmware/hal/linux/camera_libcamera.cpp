// libcamera capture for dotcamd. Uses only API that exists in libcamera
// 0.0.3 (Debian 12) and in the newer releases of Raspberry Pi OS.
// common/ is C without extern "C" guards of its own.
extern "C" {
#include "common/image.h"
}
#include "firmware/hal/linux/camera_libcamera.h"

#include <sys/mman.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <libcamera/libcamera.h>

using namespace libcamera;

namespace {

struct Mapping {
    void *base;
    size_t length;
};

} // namespace

struct dc_libcamera {
    std::unique_ptr<CameraManager> manager;
    std::shared_ptr<Camera> camera;
    std::unique_ptr<CameraConfiguration> config;
    std::unique_ptr<FrameBufferAllocator> allocator;
    std::vector<std::unique_ptr<Request>> requests;
    std::map<const FrameBuffer *, const uint8_t *> y_plane; // into the mappings
    std::vector<Mapping> mappings;                          // one per dmabuf fd
    Stream *stream = nullptr;
    bool acquired = false, started = false;
    int32_t width = 0, height = 0, stride = 0;
    uint32_t fps_milli = 0;
    std::string sensor;
    dc_clock clock{};

    // Filled by libcamera's thread, emptied by capture(); it can never hold
    // more than the requests in flight, so it is bounded by their count.
    std::mutex lock;
    std::condition_variable ready;
    std::deque<Request *> done;
    Request *lent = nullptr; // its buffer is the frame the app is reading

    void on_complete(Request *request)
    {
        if (request->status() == Request::RequestCancelled)
            return;
        {
            std::lock_guard<std::mutex> guard(lock);
            done.push_back(request);
        }
        ready.notify_one();
    }

    void requeue(Request *request)
    {
        request->reuse(Request::ReuseBuffers);
        camera->queueRequest(request);
    }
};

namespace {

void set_error(char *err, size_t cap, const std::string &msg) { std::snprintf(err, cap, "%s", msg.c_str()); }

// "/base/axi/.../imx708@1a" -> "imx708": what a user calls the sensor.
std::string sensor_from_id(const std::string &id)
{
    std::string s = id.substr(id.find_last_of('/') == std::string::npos ? 0 : id.find_last_of('/') + 1);
    return s.substr(0, s.find('@'));
}

int map_buffers(dc_libcamera *c, char *err, size_t cap)
{
    std::map<int, size_t> extent; // fd -> bytes the planes need
    for (const std::unique_ptr<FrameBuffer> &b : c->allocator->buffers(c->stream))
        for (const FrameBuffer::Plane &p : b->planes())
            extent[p.fd.get()] = std::max(extent[p.fd.get()], size_t(p.offset) + p.length);
    std::map<int, const uint8_t *> base;
    for (const auto &e : extent) {
        void *m = mmap(nullptr, e.second, PROT_READ, MAP_SHARED, e.first, 0);
        if (m == MAP_FAILED) {
            set_error(err, cap, "camera " + c->sensor + ": cannot map a frame buffer: " + std::strerror(errno));
            return -1;
        }
        c->mappings.push_back({m, e.second});
        base[e.first] = static_cast<const uint8_t *>(m);
    }
    for (const std::unique_ptr<FrameBuffer> &b : c->allocator->buffers(c->stream)) {
        const FrameBuffer::Plane &y = b->planes()[0];
        if (size_t(y.offset) + size_t(c->stride) * size_t(c->height) > extent[y.fd.get()]) {
            set_error(err, cap, "camera " + c->sensor + ": Y plane smaller than stride x height");
            return -1;
        }
        c->y_plane[b.get()] = base[y.fd.get()] + y.offset;
    }
    return 0;
}

int start_camera(dc_libcamera *c, const dc_libcamera_config *cfg, char *err, size_t cap)
{
    std::vector<StreamRole> roles{StreamRole::Viewfinder};
    c->config = c->camera->generateConfiguration(roles);
    if (!c->config || c->config->size() != 1) {
        set_error(err, cap, "camera " + c->sensor + ": no viewfinder stream configuration");
        return -1;
    }
    StreamConfiguration &sc = c->config->at(0);
    sc.pixelFormat = formats::YUV420;
    sc.size = Size(unsigned(cfg->width), unsigned(cfg->height));
    sc.bufferCount = 4;
    if (c->config->validate() == CameraConfiguration::Invalid) {
        set_error(err, cap, "camera " + c->sensor + ": mode " + std::to_string(cfg->width) + "x" +
                                std::to_string(cfg->height) + " YUV420 is not supported; check width/height in board.conf");
        return -1;
    }
    if (sc.pixelFormat != formats::YUV420 && sc.pixelFormat != formats::NV12) {
        set_error(err, cap, "camera " + c->sensor + ": offers " + sc.pixelFormat.toString() +
                                ", not YUV420 or NV12 (a grey Y plane is needed)");
        return -1;
    }
    if (c->camera->configure(c->config.get()) < 0) {
        set_error(err, cap, "camera " + c->sensor + ": configure failed (see libcamera's log above)");
        return -1;
    }
    c->stream = sc.stream();
    c->width = int32_t(sc.size.width);
    c->height = int32_t(sc.size.height);
    c->stride = int32_t(sc.stride);
    c->allocator = std::make_unique<FrameBufferAllocator>(c->camera);
    if (c->allocator->allocate(c->stream) < 0 || c->allocator->buffers(c->stream).empty()) {
        set_error(err, cap, "camera " + c->sensor + ": cannot allocate frame buffers (CMA memory: check dtoverlay cma)");
        return -1;
    }
    if (map_buffers(c, err, cap) != 0)
        return -1;
    ControlList controls(controls::controls);
    int64_t frame_us = int64_t(1000000000LL / std::max<uint32_t>(cfg->fps_milli, 100u));
    if (cfg->exposure_us != 0) {
        controls.set(controls::AeEnable, false);
        controls.set(controls::ExposureTime, int32_t(std::min<uint32_t>(cfg->exposure_us, uint32_t(frame_us))));
    }
    if (cfg->gain_milli != 0)
        controls.set(controls::AnalogueGain, float(cfg->gain_milli) / 1000.0f);
    const int64_t limits[2] = {frame_us, frame_us};
    controls.set(controls::FrameDurationLimits, Span<const int64_t, 2>(limits));
    for (const std::unique_ptr<FrameBuffer> &b : c->allocator->buffers(c->stream)) {
        std::unique_ptr<Request> r = c->camera->createRequest();
        if (!r || r->addBuffer(c->stream, b.get()) < 0) {
            set_error(err, cap, "camera " + c->sensor + ": cannot create a capture request");
            return -1;
        }
        c->requests.push_back(std::move(r));
    }
    c->camera->requestCompleted.connect(c, &dc_libcamera::on_complete);
    if (c->camera->start(&controls) < 0) {
        set_error(err, cap, "camera " + c->sensor + ": start failed (see libcamera's log above)");
        return -1;
    }
    c->started = true;
    for (std::unique_ptr<Request> &r : c->requests)
        if (c->camera->queueRequest(r.get()) < 0) {
            set_error(err, cap, "camera " + c->sensor + ": cannot queue a capture request");
            return -1;
        }
    return 0;
}

void camera_info(void *ctx, dc_camera_info *info)
{
    const dc_libcamera *c = static_cast<const dc_libcamera *>(ctx);
    std::memset(info, 0, sizeof *info);
    info->width = c->width;
    info->height = c->height;
    info->max_rate_mfps = c->fps_milli;
    std::snprintf(info->sensor, sizeof info->sensor, "%s", c->sensor.c_str());
}

int camera_capture(void *ctx, dc_camera_frame *frame)
{
    dc_libcamera *c = static_cast<dc_libcamera *>(ctx);
    std::vector<Request *> stale;
    Request *newest = nullptr;
    {
        std::unique_lock<std::mutex> guard(c->lock);
        // Two frame times and a margin: a sensor that sends nothing is a failed frame, not a hang.
        auto limit = std::chrono::microseconds(2000000000LL / std::max<uint32_t>(c->fps_milli, 100u) + 200000);
        if (!c->ready.wait_for(guard, limit, [c] { return !c->done.empty(); }))
            return -1;
        newest = c->done.back();
        c->done.pop_back();
        stale.assign(c->done.begin(), c->done.end());
        c->done.clear();
    }
    for (Request *r : stale) // older frames are dropped: the app wants the newest view
        c->requeue(r);
    if (c->lent != nullptr)
        c->requeue(c->lent);
    c->lent = newest;
    if (newest->status() != Request::RequestComplete)
        return -1;
    FrameBuffer *b = newest->buffers().begin()->second;
    if (b->metadata().status != FrameMetadata::FrameSuccess)
        return -1;
    if (dc_image_init(&frame->image, c->width, c->height, c->stride, c->y_plane[b]) != 0)
        return -1;
    // V4L2 stamps buffers with CLOCK_MONOTONIC, dc_monotonic_clock's base.
    frame->timestamp_us = b->metadata().timestamp / 1000u;
    frame->sequence = b->metadata().sequence;
    return 0;
}

} // namespace

extern "C" dc_libcamera *dc_libcamera_open(const dc_libcamera_config *cfg, dc_clock clock, char *err, size_t err_cap)
{
    std::unique_ptr<dc_libcamera> c = std::make_unique<dc_libcamera>();
    c->clock = clock;
    c->fps_milli = cfg->fps_milli;
    c->manager = std::make_unique<CameraManager>();
    if (c->manager->start() < 0) {
        set_error(err, err_cap, "libcamera did not start (check that /dev/media* and /dev/video* exist and are readable)");
        c->manager.reset();
        return nullptr;
    }
    std::vector<std::shared_ptr<Camera>> cams = c->manager->cameras();
    std::string want = cfg->camera_id != nullptr ? cfg->camera_id : "";
    std::string seen;
    for (const std::shared_ptr<Camera> &k : cams) {
        seen += (seen.empty() ? "" : ", ") + k->id();
        if (!c->camera && (want.empty() || k->id().find(want) != std::string::npos))
            c->camera = k;
    }
    if (!c->camera) {
        if (cams.empty())
            set_error(err, err_cap,
                      "no camera found by libcamera" + (want.empty() ? std::string() : " (wanted '" + want + "')") +
                          ": check the ribbon cable and its orientation, camera_auto_detect=1 (or the sensor's"
                          " dtoverlay) in /boot/firmware/config.txt, and `rpicam-hello --list-cameras`");
        else
            set_error(err, err_cap, "no camera matches camera_id '" + want + "' in board.conf; libcamera has: " + seen);
        dc_libcamera_close(c.release());
        return nullptr;
    }
    c->sensor = sensor_from_id(c->camera->id());
    if (c->camera->acquire() < 0) {
        set_error(err, err_cap, "camera " + c->camera->id() +
                                    " is busy: another program holds it (rpicam-*, a second dotcamd; "
                                    "`systemctl status dotcamd`, `fuser -v /dev/media*`)");
        dc_libcamera_close(c.release());
        return nullptr;
    }
    c->acquired = true;
    if (start_camera(c.get(), cfg, err, err_cap) != 0) {
        dc_libcamera_close(c.release());
        return nullptr;
    }
    return c.release();
}

extern "C" void dc_libcamera_close(dc_libcamera *c)
{
    if (c == nullptr)
        return;
    if (c->started)
        c->camera->stop();
    if (c->camera)
        c->camera->requestCompleted.disconnect(c);
    c->requests.clear();
    for (const Mapping &m : c->mappings)
        munmap(m.base, m.length);
    c->allocator.reset();
    if (c->acquired)
        c->camera->release();
    c->config.reset();
    c->camera.reset();
    c->manager.reset(); // stops it
    delete c;
}

extern "C" dc_camera dc_libcamera_hal(dc_libcamera *c)
{
    dc_camera h = {c, camera_info, camera_capture};
    return h;
}
