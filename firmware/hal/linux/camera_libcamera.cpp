// libcamera capture for dotcamd. Uses only API that exists in libcamera
// 0.0.3 (Debian 12) and 0.4 (Debian 13), and in the releases of Raspberry
// Pi OS between them: the same source builds against both with -Werror.
// common/ is C without extern "C" guards of its own.
extern "C" {
#include "common/image.h"
#include "firmware/hal/linux/grey_frame.h"
}
#include "firmware/hal/linux/camera_libcamera.h"

#include <sys/mman.h>
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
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

// The pixel formats whose Y is the grey dotcal needs, in the order they are
// asked for: grey as the sensor gives it (a mono sensor's R8), then the
// planar Y of the 4:2:0 formats (read in place: Raspberry Pi's ISP, the
// virtual camera), then packed 4:2:2 (UVC webcams; Y copied out, one byte
// in two).
struct GreyFormat {
    PixelFormat format;
    dc_grey_layout layout;
};

const GreyFormat kGreyFormats[] = {
    {formats::R8, DC_GREY_PLANAR},     {formats::YUV420, DC_GREY_PLANAR}, {formats::NV12, DC_GREY_PLANAR},
    {formats::NV21, DC_GREY_PLANAR},   {formats::YVU420, DC_GREY_PLANAR}, {formats::YUYV, DC_GREY_Y_EVEN},
    {formats::YVYU, DC_GREY_Y_EVEN},   {formats::UYVY, DC_GREY_Y_ODD},    {formats::VYUY, DC_GREY_Y_ODD},
};

const GreyFormat *grey_format(const PixelFormat &f)
{
    for (const GreyFormat &g : kGreyFormats)
        if (g.format == f)
            return &g;
    return nullptr;
}

std::string grey_format_names()
{
    std::string names;
    for (const GreyFormat &g : kGreyFormats)
        names += (names.empty() ? "" : ", ") + g.format.toString();
    return names;
}

} // namespace

struct dc_libcamera {
    std::unique_ptr<CameraManager> manager;
    std::shared_ptr<Camera> camera;
    std::unique_ptr<CameraConfiguration> config;
    std::unique_ptr<FrameBufferAllocator> allocator;
    std::vector<std::unique_ptr<Request>> requests;
    std::map<const FrameBuffer *, dc_grey_plane> y_plane; // into the mappings
    std::vector<Mapping> mappings;                        // one per dmabuf fd
    Stream *stream = nullptr;
    bool acquired = false, started = false;
    int32_t width = 0, height = 0, stride = 0;
    dc_grey_format grey{};
    std::vector<uint8_t> scratch; // packed formats' grey, sized once for the mode
    uint32_t fps_milli = 0;
    std::string sensor;
    dc_clock clock{};
    std::string why; // the last capture's failure, for the host's LOG and dotcamd's log

    // Set by libcamera's thread when the camera goes away (unplugged, its
    // driver unbound): from then on every capture fails at once.
    std::atomic<bool> gone{false};
    // Set before stop(), which cancels what is in flight: only then is a
    // cancelled request dropped. A pipeline that fails to queue a request
    // to its device also completes it as cancelled, and that one must come
    // back to capture() to be reported and queued again, or the requests
    // in flight would run out one failure at a time.
    std::atomic<bool> stopping{false};
    // Requests libcamera refused to queue again (capture thread only): tried
    // again at each capture, and named when no frame comes.
    std::vector<Request *> unqueued;

    // Filled by libcamera's thread, emptied by capture(); it can never hold
    // more than the requests in flight, so it is bounded by their count.
    std::mutex lock;
    std::condition_variable ready;
    std::deque<Request *> done;
    Request *lent = nullptr; // its buffer is the frame the app is reading

    void on_disconnected()
    {
        {
            std::lock_guard<std::mutex> guard(lock); // else capture() could miss the wake-up
            gone = true;
        }
        ready.notify_one();
    }

    void on_complete(Request *request)
    {
        if (request->status() == Request::RequestCancelled && stopping)
            return;
        {
            std::lock_guard<std::mutex> guard(lock);
            done.push_back(request);
        }
        ready.notify_one();
    }

    // A pipeline handler that fills a buffer without a device (libcamera
    // 0.4's virtual camera) leaves the buffer's metadata as it was, and a
    // new FrameBuffer's is uninitialised: its status then reads as garbage
    // (seen as "frame 65535 failed" on the qemu board). Each buffer's
    // metadata is therefore set to "success, no sequence, no timestamp"
    // before it is queued; a handler with a device overwrites all three, and
    // take_frame falls back to the request's SensorTimestamp and its own
    // count where the handler left them.
    static void blank_metadata(Request *request)
    {
        for (const auto &entry : request->buffers()) {
            FrameMetadata &m = const_cast<FrameMetadata &>(entry.second->metadata());
            m.status = FrameMetadata::FrameSuccess;
            m.sequence = NO_SEQUENCE;
            m.timestamp = 0;
        }
    }
    static constexpr unsigned int NO_SEQUENCE = ~0u;
    unsigned int completed = 0; // frames taken, the sequence where the handler gives none

    int queue(Request *request)
    {
        blank_metadata(request);
        return camera->queueRequest(request);
    }

    void requeue(Request *request)
    {
        request->reuse(Request::ReuseBuffers);
        if (queue(request) < 0)
            unqueued.push_back(request);
    }

    void requeue_refused()
    {
        std::vector<Request *> again;
        again.swap(unqueued);
        for (Request *r : again)
            if (queue(r) < 0)
                unqueued.push_back(r);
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
    std::map<int, Mapping> base;
    for (const auto &e : extent) {
        void *m = mmap(nullptr, e.second, PROT_READ, MAP_SHARED, e.first, 0);
        if (m == MAP_FAILED) {
            set_error(err, cap, "camera " + c->sensor + ": cannot map a frame buffer: " + std::strerror(errno));
            return -1;
        }
        c->mappings.push_back({m, e.second});
        base[e.first] = {m, e.second};
    }
    for (const std::unique_ptr<FrameBuffer> &b : c->allocator->buffers(c->stream)) {
        const FrameBuffer::Plane &y = b->planes()[0];
        const Mapping &m = base[y.fd.get()];
        dc_grey_plane plane = {static_cast<const uint8_t *>(m.base), m.length, size_t(y.offset), size_t(y.length)};
        const char *why = "";
        if (dc_grey_check(&c->grey, &plane, &why) != 0) {
            set_error(err, cap, "camera " + c->sensor + ": frame buffer refused: " + why);
            return -1;
        }
        c->y_plane[b.get()] = plane;
    }
    return 0;
}

// Asks for each format of kGreyFormats in turn and keeps the first the
// camera's validate() leaves as asked; a camera that adjusts every one of
// them may still have landed on one of them (the virtual camera turns any
// request into NV12), else it offers nothing with a grey plane.
const GreyFormat *choose_format(dc_libcamera *c, const dc_libcamera_config *cfg, char *err, size_t cap)
{
    StreamConfiguration &sc = c->config->at(0);
    const GreyFormat *landed = nullptr;
    std::string refused;
    for (const GreyFormat &g : kGreyFormats) {
        sc.pixelFormat = g.format;
        sc.size = Size(unsigned(cfg->width), unsigned(cfg->height));
        sc.bufferCount = 4;
        CameraConfiguration::Status st = c->config->validate();
        if (st == CameraConfiguration::Invalid)
            continue;
        if (sc.pixelFormat == g.format && sc.size == Size(unsigned(cfg->width), unsigned(cfg->height)))
            return &g;
        if (landed == nullptr && grey_format(sc.pixelFormat) != nullptr &&
            sc.size == Size(unsigned(cfg->width), unsigned(cfg->height)))
            landed = grey_format(sc.pixelFormat);
        refused = sc.pixelFormat.toString() + " " + sc.size.toString();
    }
    if (landed != nullptr) {
        sc.pixelFormat = landed->format;
        sc.size = Size(unsigned(cfg->width), unsigned(cfg->height));
        sc.bufferCount = 4;
        if (c->config->validate() != CameraConfiguration::Invalid && sc.pixelFormat == landed->format)
            return landed;
    }
    std::string mode = std::to_string(cfg->width) + "x" + std::to_string(cfg->height);
    if (refused.empty())
        set_error(err, cap, "camera " + c->sensor + ": mode " + mode + " is not supported in any of " +
                                grey_format_names() + "; check width/height in board.conf");
    else
        set_error(err, cap, "camera " + c->sensor + ": mode " + mode + " in " + grey_format_names() +
                                " is not supported (the camera offers " + refused +
                                " instead); check width/height in board.conf");
    return nullptr;
}

bool has_control(const dc_libcamera *c, const ControlId &id)
{
    return c->camera->controls().find(&id) != c->camera->controls().end();
}

// The board's exposure, gain and frame rate where the camera has those
// controls; what it lacks is said once here (a webcam or the virtual camera
// runs on its own exposure), never a reason to refuse the camera.
ControlList start_controls(const dc_libcamera *c, const dc_libcamera_config *cfg)
{
    ControlList controls(controls::controls);
    int64_t frame_us = int64_t(1000000000LL / std::max<uint32_t>(cfg->fps_milli, 100u));
    std::string missing;
    if (cfg->exposure_us != 0) {
        if (has_control(c, controls::ExposureTime)) {
            if (has_control(c, controls::AeEnable))
                controls.set(controls::AeEnable, false);
            controls.set(controls::ExposureTime, int32_t(std::min<uint32_t>(cfg->exposure_us, uint32_t(frame_us))));
        } else {
            missing += "ExposureTime (exposure_us = " + std::to_string(cfg->exposure_us) + ")";
        }
    }
    if (cfg->gain_milli != 0) {
        if (has_control(c, controls::AnalogueGain))
            controls.set(controls::AnalogueGain, float(cfg->gain_milli) / 1000.0f);
        else
            missing += std::string(missing.empty() ? "" : ", ") + "AnalogueGain (gain_milli = " +
                       std::to_string(cfg->gain_milli) + ")";
    }
    if (has_control(c, controls::FrameDurationLimits)) {
        const int64_t limits[2] = {frame_us, frame_us};
        controls.set(controls::FrameDurationLimits, Span<const int64_t, 2>(limits));
    }
    if (!missing.empty())
        std::fprintf(stderr, "dotcamd: camera: %s has no %s control: not applied, the camera sets its own\n",
                     c->sensor.c_str(), missing.c_str());
    return controls;
}

bool exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

std::string allocation_error(const dc_libcamera *c, int rc)
{
    std::string head = "camera " + c->sensor + ": cannot allocate frame buffers";
    // A camera without buffers of its own (the virtual camera, some USB
    // pipelines) takes them from a dma-buf provider; without one there is
    // nothing to capture into, whatever the memory.
    if (!exists("/dev/udmabuf") && !exists("/dev/dma_heap"))
        return head + ": no dma-buf provider: /dev/udmabuf or /dev/dma_heap missing "
                      "(a kernel with CONFIG_UDMABUF or CONFIG_DMABUF_HEAPS, and access to the device)";
    return head + " (" + std::strerror(rc < 0 ? -rc : ENOMEM) + "; CMA memory: check dtoverlay cma)";
}

int start_camera(dc_libcamera *c, const dc_libcamera_config *cfg, char *err, size_t cap)
{
    std::vector<StreamRole> roles{StreamRole::Viewfinder};
    c->config = c->camera->generateConfiguration(roles);
    if (!c->config || c->config->size() != 1) {
        set_error(err, cap, "camera " + c->sensor + ": no viewfinder stream configuration");
        return -1;
    }
    const GreyFormat *chosen = choose_format(c, cfg, err, cap);
    if (chosen == nullptr)
        return -1;
    StreamConfiguration &sc = c->config->at(0);
    if (c->camera->configure(c->config.get()) < 0) {
        set_error(err, cap, "camera " + c->sensor + ": configure failed (see libcamera's log above)");
        return -1;
    }
    c->stream = sc.stream();
    c->width = int32_t(sc.size.width);
    c->height = int32_t(sc.size.height);
    c->stride = int32_t(sc.stride);
    c->grey = {chosen->layout, c->width, c->height, c->stride};
    c->scratch.assign(dc_grey_scratch_bytes(&c->grey), 0);
    std::fprintf(stderr, "dotcamd: camera: %s: %dx%d %s, stride %d, %s (asked in order: %s)\n", c->sensor.c_str(),
                 int(c->width), int(c->height), sc.pixelFormat.toString().c_str(), int(c->stride),
                 chosen->layout == DC_GREY_PLANAR ? "grey = Y plane, read in place"
                                                  : "grey = Y bytes, copied out of each frame",
                 grey_format_names().c_str());
    ControlList controls = start_controls(c, cfg); // said before buffers, which may be what fails
    c->allocator = std::make_unique<FrameBufferAllocator>(c->camera);
    int rc = c->allocator->allocate(c->stream);
    if (rc < 0 || c->allocator->buffers(c->stream).empty()) {
        set_error(err, cap, allocation_error(c, rc));
        return -1;
    }
    if (map_buffers(c, err, cap) != 0)
        return -1;
    for (const std::unique_ptr<FrameBuffer> &b : c->allocator->buffers(c->stream)) {
        std::unique_ptr<Request> r = c->camera->createRequest();
        if (!r || r->addBuffer(c->stream, b.get()) < 0) {
            set_error(err, cap, "camera " + c->sensor + ": cannot create a capture request");
            return -1;
        }
        c->requests.push_back(std::move(r));
    }
    c->camera->requestCompleted.connect(c, &dc_libcamera::on_complete);
    c->camera->disconnected.connect(c, &dc_libcamera::on_disconnected);
    if (c->camera->start(&controls) < 0) {
        set_error(err, cap, "camera " + c->sensor + ": start failed (see libcamera's log above)");
        return -1;
    }
    c->started = true;
    for (std::unique_ptr<Request> &r : c->requests)
        if (c->queue(r.get()) < 0) {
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

// One frame, or the reason there is none in c->why.
int take_frame(dc_libcamera *c, dc_camera_frame *frame)
{
    std::vector<Request *> stale;
    Request *newest = nullptr;
    c->requeue_refused();
    {
        std::unique_lock<std::mutex> guard(c->lock);
        // Two frame times and a margin: a sensor that sends nothing is a failed frame, not a hang.
        int64_t limit_us = 2000000000LL / std::max<uint32_t>(c->fps_milli, 100u) + 200000;
        bool got = c->ready.wait_for(guard, std::chrono::microseconds(limit_us),
                                     [c] { return c->gone || !c->done.empty(); });
        if (c->gone) {
            c->why = "camera " + c->sensor + " disconnected (cable, power or its driver); restart dotcamd once it is back";
            return -1;
        }
        if (!got) {
            c->why = "camera " + c->sensor + ": no frame within " + std::to_string(limit_us / 1000) + " ms " +
                     (c->unqueued.empty() ? std::string("(the sensor stopped sending)")
                                          : "(" + std::to_string(c->unqueued.size()) + " of " +
                                                std::to_string(c->requests.size()) +
                                                " capture requests refused by libcamera: see its log above)");
            return -1;
        }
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
    FrameBuffer *b = newest->buffers().begin()->second;
    if (newest->status() == Request::RequestCancelled) {
        c->why = "camera " + c->sensor + ": a capture request was cancelled by the pipeline (it could not be "
                 "queued to the device: see libcamera's log above)";
        return -1;
    }
    if (newest->status() != Request::RequestComplete || b->metadata().status != FrameMetadata::FrameSuccess) {
        c->why = "camera " + c->sensor + ": frame " + std::to_string(b->metadata().sequence) +
                 " failed (libcamera reported an error for its request)";
        return -1;
    }
    const char *why = "";
    if (dc_grey_extract(&c->grey, &c->y_plane[b], c->scratch.data(), c->scratch.size(), &frame->image, &why) != 0) {
        c->why = "camera " + c->sensor + ": frame refused: " + why;
        return -1;
    }
    // V4L2 stamps buffers with CLOCK_MONOTONIC, dc_monotonic_clock's base;
    // the virtual camera stamps only the request (SensorTimestamp, the same clock).
    uint64_t stamp_ns = b->metadata().timestamp;
    if (stamp_ns == 0)
        stamp_ns = static_cast<uint64_t>(newest->metadata().get(controls::SensorTimestamp).value_or(0));
    frame->timestamp_us = stamp_ns / 1000u;
    frame->sequence = b->metadata().sequence == dc_libcamera::NO_SEQUENCE ? c->completed : b->metadata().sequence;
    c->completed++;
    return 0;
}

int camera_capture(void *ctx, dc_camera_frame *frame) { return take_frame(static_cast<dc_libcamera *>(ctx), frame); }

const char *camera_last_error(void *ctx) { return static_cast<dc_libcamera *>(ctx)->why.c_str(); }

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
    std::string want = cfg->camera_id != nullptr ? cfg->camera_id : "";
    std::string seen;
    size_t count = 0;
    {
        // The list's references must go before the manager does (a Camera
        // released after it stops is deleted on a thread that has gone:
        // libcamera 0.4 crashes), so it lives in this block only.
        std::vector<std::shared_ptr<Camera>> cams = c->manager->cameras();
        count = cams.size();
        for (const std::shared_ptr<Camera> &k : cams) {
            seen += (seen.empty() ? "" : ", ") + k->id();
            if (!c->camera && (want.empty() || k->id().find(want) != std::string::npos))
                c->camera = k;
        }
    }
    if (!c->camera) {
        if (count == 0)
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
    c->stopping = true;
    if (c->started)
        c->camera->stop();
    if (c->camera) {
        c->camera->requestCompleted.disconnect(c);
        c->camera->disconnected.disconnect(c);
    }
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
    dc_camera h = {c, camera_info, camera_capture, camera_last_error};
    return h;
}
