#include "retrace/sim/renderer.h"

#define GL_GLEXT_PROTOTYPES
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/gl.h>
#include <GL/glext.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "src/sim/world_mesh.h"

namespace retrace::sim {
namespace {

constexpr const char* kVertexShader = R"glsl(#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec2 material;
uniform mat4 view_projection;
out vec3 world;
out vec3 world_normal;
out vec2 kind;
void main() {
  world = position;
  world_normal = normal;
  kind = material;
  gl_Position = view_projection * vec4(position, 1.0);
}
)glsl";

// Texture detail at several scales (so that Fast-Hessian finds blobs of
// several sizes) from one tiling noise texture with mipmaps, projected along
// the surface's dominant axis; lambert light and distance fog to the sky.
constexpr const char* kFragmentShader = R"glsl(#version 330 core
in vec3 world;
in vec3 world_normal;
in vec2 kind;
uniform vec3 eye;
uniform vec3 sun;
uniform float brightness;
uniform float visibility_m;
uniform vec3 sky;
uniform float snow_cover;
uniform float detail_contrast;
uniform sampler2D detail_texture;
out vec4 colour;
void main() {
  float distance_m = length(world - eye);
  vec3 n = normalize(world_normal);
  vec3 a = abs(n);
  vec2 uv = a.z > max(a.x, a.y) ? world.xy : (a.x > a.y ? world.yz : world.xz);
  vec4 coarse = texture(detail_texture, uv * 0.013);
  // A negative LOD bias keeps the ground sharp at the grazing angles a
  // low-flying camera sees it at (llvmpipe has no cheap anisotropic filter).
  vec4 middle = texture(detail_texture, uv * 0.11 + 0.37, -1.0);
  vec4 fine = texture(detail_texture, uv * 0.6 + 0.71, -1.5);
  float detail = 0.45 * middle.r + 0.35 * fine.g + 0.2 * coarse.b;
  vec3 base;
  if (kind.x < 0.5) {            // terrain: grass, dirt and rock by slope and height
    vec3 grass = mix(vec3(0.2, 0.34, 0.1), vec3(0.45, 0.5, 0.2), coarse.r);
    vec3 dirt = vec3(0.47, 0.37, 0.24);
    vec3 rock = vec3(0.5, 0.48, 0.46);
    float steep = smoothstep(0.75, 0.95, n.z);
    base = mix(rock, mix(dirt, grass, smoothstep(0.35, 0.65, middle.b)), steep);
    base = mix(base, vec3(0.92), max(snow_cover, smoothstep(35.0, 55.0, world.z)));  // snow caps
  } else if (kind.x < 1.5) {     // rock
    base = vec3(0.58, 0.55, 0.52) * kind.y;
  } else if (kind.x < 2.5) {     // trunk
    base = vec3(0.38, 0.27, 0.16) * kind.y;
  } else if (kind.x < 3.5) {     // crown
    base = vec3(0.14, 0.34, 0.13) * kind.y;
  } else {                       // a moving occluder: painted, unlike anything taught
    base = vec3(0.85, 0.4, 0.18) * kind.y;
  }
  if (kind.x > 0.5 && kind.x < 3.5) base = mix(base, vec3(0.85), 0.6 * snow_cover);  // snow on rocks and trees
  base *= mix(1.0, 0.25 + 1.5 * detail, detail_contrast);
  vec3 lit = brightness * base * (0.35 + 0.75 * max(dot(n, sun), 0.0));
  float fog = 1.0 - exp(-distance_m / visibility_m);
  colour = vec4(mix(lit, sky, fog), 1.0);
}
)glsl";

GLuint Compile(GLenum type, const char* source, std::string* log) {
  const GLuint shader = glCreateShader(type);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char text[2048];
    glGetShaderInfoLog(shader, sizeof text, nullptr, text);
    *log = text;
    glDeleteShader(shader);
    return 0;
  }
  return shader;
}

void DescribeVertexLayout() {
  for (GLuint a = 0; a < 3; ++a) glEnableVertexAttribArray(a);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex), reinterpret_cast<void*>(0));
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex), reinterpret_cast<void*>(3 * sizeof(float)));
  glVertexAttribPointer(2, 2, GL_FLOAT, GL_FALSE, sizeof(Vertex), reinterpret_cast<void*>(6 * sizeof(float)));
}

// Clear blue, greyed and dimmed by haze (the fog and the sky are one).
cv::Vec3f SkyColour(const Lighting& lighting) {
  const float haze = static_cast<float>(std::clamp(1 - lighting.visibility_m / Lighting{}.visibility_m, 0.0, 1.0));
  const cv::Vec3f clear(0.62f, 0.74f, 0.9f), grey(0.72f, 0.74f, 0.76f);
  return (clear * (1 - haze) + grey * haze) * static_cast<float>(std::min(1.0, lighting.brightness + 0.2));
}

// Whether any of the box lies on the inner side of every frustum plane
// (Gribb and Hartmann's planes from the rows of the view-projection
// matrix): for each plane, the box corner furthest along its normal.
bool MeetsFrustum(const cv::Matx44d& vp, const Vec3& low, const Vec3& high) {
  for (int axis = 0; axis < 3; ++axis) {
    for (double sign : {1.0, -1.0}) {
      double plane[4];
      for (int c = 0; c < 4; ++c) plane[c] = vp(3, c) + sign * vp(axis, c);
      const double x = plane[0] > 0 ? high.x : low.x, y = plane[1] > 0 ? high.y : low.y,
                   z = plane[2] > 0 ? high.z : low.z;
      if (plane[0] * x + plane[1] * y + plane[2] * z + plane[3] < 0) return false;
    }
  }
  return true;
}

double DistanceToBox(const cv::Vec3d& eye, const Vec3& low, const Vec3& high) {
  const double dx = std::max({low.x - eye[0], 0.0, eye[0] - high.x});
  const double dy = std::max({low.y - eye[1], 0.0, eye[1] - high.y});
  const double dz = std::max({low.z - eye[2], 0.0, eye[2] - high.z});
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

}  // namespace

Status Lighting::Check() const {
  if (!(sun_elevation_deg > 0 && sun_elevation_deg <= 90)) {
    return Status::InvalidArgument("lighting: sun_elevation_deg must be in (0, 90]");
  }
  if (!std::isfinite(sun_azimuth_deg)) return Status::InvalidArgument("lighting: sun_azimuth_deg must be finite");
  if (!(brightness > 0 && brightness <= 4)) return Status::InvalidArgument("lighting: brightness must be in (0, 4]");
  if (!(visibility_m >= 5 && visibility_m <= 1e5)) {
    return Status::InvalidArgument("lighting: visibility_m must be in [5, 100000] m");
  }
  return Status::Ok();
}

Status CameraOptions::Check() const {
  if (width < 64 || height < 64 || width > 4096 || height > 4096) {
    return Status::InvalidArgument("camera: size must be 64-4096 px each way");
  }
  if (!(diagonal_fov_deg > 10 && diagonal_fov_deg < 170)) {
    return Status::InvalidArgument("camera: diagonal_fov_deg must be in (10, 170)");
  }
  if (!(noise_sigma >= 0)) return Status::InvalidArgument("camera: noise_sigma must be >= 0");
  return Status::Ok();
}

struct Renderer::Impl {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  GLuint framebuffer = 0, colour_buffer = 0, depth_buffer = 0, program = 0, vao = 0, vbo = 0, ebo = 0, texture = 0;
  GLuint dynamic_vao = 0, dynamic_vbo = 0;  // occluders, rebuilt every frame
  GLsizei indices = 0;
  DrawOrder order = DrawOrder::kVisibleNearFirst;
  std::vector<Tile> tiles;
  std::vector<std::pair<double, std::size_t>> visible;  // this frame's: distance, tile
  GLint view_projection = -1, eye = -1, sun = -1, brightness = -1, visibility = -1, sky = -1, snow_cover = -1,
        detail_contrast = -1;
  Landscape landscape = Landscape::kMixed;
  Lighting lighting;
  std::vector<Vertex> dynamic_vertices;
  CameraOptions camera;
  double focal = 0;
  std::string name;
  cv::Mat rgba, grey_upside_down;
  std::mt19937_64 noise_random{11};

  // DrawOrder, with this frame's view-projection and camera position.
  void DrawWorld(const cv::Matx44d& vp, const cv::Vec3d& camera_position) {
    if (order == DrawOrder::kEverything) {
      glDrawElements(GL_TRIANGLES, indices, GL_UNSIGNED_INT, nullptr);
      return;
    }
    visible.clear();
    for (std::size_t t = 0; t < tiles.size(); ++t) {
      const Tile& tile = tiles[t];
      if (MeetsFrustum(vp, tile.low, tile.high)) {
        visible.emplace_back(DistanceToBox(camera_position, tile.low, tile.high), t);
      }
    }
    std::sort(visible.begin(), visible.end());
    for (const auto& [distance, t] : visible) {
      const Tile& tile = tiles[t];
      glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(tile.index_count), GL_UNSIGNED_INT,
                     reinterpret_cast<void*>(static_cast<std::uintptr_t>(tile.first_index) * sizeof(std::uint32_t)));
    }
  }

  ~Impl() {
    if (display == EGL_NO_DISPLAY) return;
    if (context != EGL_NO_CONTEXT) {
      eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context);
      glDeleteBuffers(1, &vbo);
      glDeleteBuffers(1, &ebo);
      glDeleteBuffers(1, &dynamic_vbo);
      glDeleteVertexArrays(1, &dynamic_vao);
      glDeleteTextures(1, &texture);
      glDeleteVertexArrays(1, &vao);
      glDeleteProgram(program);
      glDeleteRenderbuffers(1, &colour_buffer);
      glDeleteRenderbuffers(1, &depth_buffer);
      glDeleteFramebuffers(1, &framebuffer);
      eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      eglDestroyContext(display, context);
    }
    eglTerminate(display);
  }
};

Renderer::Renderer() : impl_(std::make_unique<Impl>()) {}
Renderer::~Renderer() = default;
Renderer::Renderer(Renderer&&) noexcept = default;
Renderer& Renderer::operator=(Renderer&&) noexcept = default;
const char* Renderer::renderer_name() const { return impl_->name.c_str(); }
double Renderer::focal_px() const { return impl_->focal; }

Status Renderer::Init(const World& world, const CameraOptions& camera, DrawOrder order) {
  Status status = camera.Check();
  if (!status.ok()) return status;
  impl_ = std::make_unique<Impl>();
  Impl& impl = *impl_;
  impl.camera = camera;
  impl.order = order;
  const double half_diagonal = 0.5 * std::hypot(camera.width, camera.height);
  impl.focal = half_diagonal / std::tan(camera.diagonal_fov_deg * M_PI / 360.0);

  auto get_platform_display =
      reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (get_platform_display != nullptr) {
    impl.display = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  }
  if (impl.display == EGL_NO_DISPLAY) impl.display = eglGetDisplay(EGL_DEFAULT_DISPLAY);
  EGLint major = 0, minor = 0;
  if (impl.display == EGL_NO_DISPLAY || !eglInitialize(impl.display, &major, &minor)) {
    impl.display = EGL_NO_DISPLAY;
    return Status::FailedPrecondition(
        "simulator: no EGL display could be made (install Mesa's libegl-mesa0 and libgl1-mesa-dri, "
        "or a GPU driver with EGL)");
  }
  eglBindAPI(EGL_OPENGL_API);
  const EGLint config_attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
  EGLConfig config = nullptr;
  EGLint configs = 0;
  eglChooseConfig(impl.display, config_attributes, &config, 1, &configs);
  const EGLint context_attributes[] = {
      EGL_CONTEXT_MAJOR_VERSION,           3,       EGL_CONTEXT_MINOR_VERSION, 3, EGL_CONTEXT_OPENGL_PROFILE_MASK,
      EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
  impl.context =
      eglCreateContext(impl.display, configs > 0 ? config : EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, context_attributes);
  if (impl.context == EGL_NO_CONTEXT || !eglMakeCurrent(impl.display, EGL_NO_SURFACE, EGL_NO_SURFACE, impl.context)) {
    return Status::FailedPrecondition("simulator: EGL could not make an OpenGL 3.3 core context (error 0x" +
                                      std::to_string(eglGetError()) + ")");
  }
  impl.name = reinterpret_cast<const char*>(glGetString(GL_RENDERER));

  glGenFramebuffers(1, &impl.framebuffer);
  glBindFramebuffer(GL_FRAMEBUFFER, impl.framebuffer);
  glGenRenderbuffers(1, &impl.colour_buffer);
  glBindRenderbuffer(GL_RENDERBUFFER, impl.colour_buffer);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, camera.width, camera.height);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, impl.colour_buffer);
  glGenRenderbuffers(1, &impl.depth_buffer);
  glBindRenderbuffer(GL_RENDERBUFFER, impl.depth_buffer);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, camera.width, camera.height);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, impl.depth_buffer);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    return Status::Internal("simulator: the offscreen framebuffer is incomplete");
  }

  std::string log;
  const GLuint vs = Compile(GL_VERTEX_SHADER, kVertexShader, &log);
  const GLuint fs = vs ? Compile(GL_FRAGMENT_SHADER, kFragmentShader, &log) : 0;
  if (!vs || !fs) return Status::Internal("simulator: shader does not compile: " + log);
  impl.program = glCreateProgram();
  glAttachShader(impl.program, vs);
  glAttachShader(impl.program, fs);
  glLinkProgram(impl.program);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint linked = 0;
  glGetProgramiv(impl.program, GL_LINK_STATUS, &linked);
  if (!linked) return Status::Internal("simulator: shader program does not link");
  impl.view_projection = glGetUniformLocation(impl.program, "view_projection");
  impl.eye = glGetUniformLocation(impl.program, "eye");
  impl.sun = glGetUniformLocation(impl.program, "sun");
  impl.brightness = glGetUniformLocation(impl.program, "brightness");
  impl.visibility = glGetUniformLocation(impl.program, "visibility_m");
  impl.sky = glGetUniformLocation(impl.program, "sky");
  impl.snow_cover = glGetUniformLocation(impl.program, "snow_cover");
  impl.detail_contrast = glGetUniformLocation(impl.program, "detail_contrast");
  impl.landscape = world.landscape();

  const Geometry geometry = BuildGeometry(world);
  impl.indices = static_cast<GLsizei>(geometry.indices.size());
  impl.tiles = geometry.tiles;
  glGenVertexArrays(1, &impl.vao);
  glBindVertexArray(impl.vao);
  glGenBuffers(1, &impl.vbo);
  glBindBuffer(GL_ARRAY_BUFFER, impl.vbo);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(geometry.vertices.size() * sizeof(Vertex)),
               geometry.vertices.data(), GL_STATIC_DRAW);
  glGenBuffers(1, &impl.ebo);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, impl.ebo);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(geometry.indices.size() * sizeof(std::uint32_t)),
               geometry.indices.data(), GL_STATIC_DRAW);
  DescribeVertexLayout();
  glGenVertexArrays(1, &impl.dynamic_vao);
  glBindVertexArray(impl.dynamic_vao);
  glGenBuffers(1, &impl.dynamic_vbo);
  glBindBuffer(GL_ARRAY_BUFFER, impl.dynamic_vbo);
  DescribeVertexLayout();
  constexpr int kTextureSide = 512;
  const std::vector<std::uint8_t> noise = NoiseTexture(kTextureSide, world.options().seed);
  glGenTextures(1, &impl.texture);
  glBindTexture(GL_TEXTURE_2D, impl.texture);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, kTextureSide, kTextureSide, 0, GL_RGBA, GL_UNSIGNED_BYTE, noise.data());
  glGenerateMipmap(GL_TEXTURE_2D);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glUseProgram(impl.program);
  glUniform1i(glGetUniformLocation(impl.program, "detail_texture"), 0);
  glEnable(GL_DEPTH_TEST);  // the generated meshes mix windings, so no culling
  impl.rgba.create(camera.height, camera.width, CV_8UC4);
  return Status::Ok();
}

Status Renderer::SetLighting(const Lighting& lighting) {
  Status status = lighting.Check();
  if (status.ok()) impl_->lighting = lighting;
  return status;
}

Status Renderer::Render(const CameraPose& pose, cv::Mat* grey, cv::Mat* colour, const std::vector<Box>& occluders) {
  Impl& impl = *impl_;
  if (impl.context == EGL_NO_CONTEXT) return Status::FailedPrecondition("simulator: Renderer::Init() first");
  eglMakeCurrent(impl.display, EGL_NO_SURFACE, EGL_NO_SURFACE, impl.context);
  const int w = impl.camera.width, h = impl.camera.height;
  // View: forward = compass heading, level; camera axes right, up, -forward.
  const double psi = pose.heading_deg * M_PI / 180;
  const cv::Vec3d forward(std::sin(psi), std::cos(psi), 0), up(0, 0, 1);
  const cv::Vec3d right = forward.cross(up);
  const cv::Vec3d eye(pose.position.x, pose.position.y, pose.position.z);
  const cv::Matx44d view(right[0], right[1], right[2], -right.dot(eye), up[0], up[1], up[2], -up.dot(eye), -forward[0],
                         -forward[1], -forward[2], forward.dot(eye), 0, 0, 0, 1);
  const double near = 0.1, far = 2000;
  const double fx = 2 * impl.focal / w, fy = 2 * impl.focal / h;
  const cv::Matx44d projection(fx, 0, 0, 0, 0, fy, 0, 0, 0, 0, -(far + near) / (far - near),
                               -2 * far * near / (far - near), 0, 0, -1, 0);
  const cv::Matx44d vp = projection * view;
  float matrix[16];
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) matrix[c * 4 + r] = static_cast<float>(vp(r, c));  // column-major
  }
  glBindFramebuffer(GL_FRAMEBUFFER, impl.framebuffer);
  glViewport(0, 0, w, h);
  const cv::Vec3f sky = SkyColour(impl.lighting);
  glClearColor(sky[0], sky[1], sky[2], 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glUseProgram(impl.program);
  glUniformMatrix4fv(impl.view_projection, 1, GL_FALSE, matrix);
  glUniform3f(impl.eye, static_cast<float>(eye[0]), static_cast<float>(eye[1]), static_cast<float>(eye[2]));
  const double azimuth = impl.lighting.sun_azimuth_deg * M_PI / 180;
  const double elevation = impl.lighting.sun_elevation_deg * M_PI / 180;
  glUniform3f(impl.sun, static_cast<float>(std::cos(elevation) * std::sin(azimuth)),
              static_cast<float>(std::cos(elevation) * std::cos(azimuth)), static_cast<float>(std::sin(elevation)));
  glUniform1f(impl.brightness, static_cast<float>(impl.lighting.brightness));
  glUniform1f(impl.visibility, static_cast<float>(impl.lighting.visibility_m));
  glUniform3f(impl.sky, sky[0], sky[1], sky[2]);
  const bool snow = impl.landscape == Landscape::kSnow;
  // Snow: the ground white and its texture at an eighth of the contrast.
  glUniform1f(impl.snow_cover, snow ? 0.9f : 0.0f);
  glUniform1f(impl.detail_contrast, snow ? 0.12f : 1.0f);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, impl.texture);
  glBindVertexArray(impl.vao);
  impl.DrawWorld(vp, eye);
  if (!occluders.empty()) {
    impl.dynamic_vertices.clear();
    for (const Box& box : occluders) AddBox(&impl.dynamic_vertices, box, kMaterialOccluder);
    glBindVertexArray(impl.dynamic_vao);
    glBindBuffer(GL_ARRAY_BUFFER, impl.dynamic_vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(impl.dynamic_vertices.size() * sizeof(Vertex)),
                 impl.dynamic_vertices.data(), GL_STREAM_DRAW);
    glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(impl.dynamic_vertices.size()));
  }
  glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, impl.rgba.data);
  if (glGetError() != GL_NO_ERROR) return Status::Internal("simulator: OpenGL reported an error while rendering");
  // OpenGL's rows start at the bottom. Grey first, then flip: a quarter of
  // the bytes to move.
  cv::cvtColor(impl.rgba, impl.grey_upside_down, cv::COLOR_RGBA2GRAY);
  cv::flip(impl.grey_upside_down, *grey, 0);
  if (impl.camera.noise_sigma > 0) {
    // A generator of our own, seeded per frame: the process-wide
    // cv::theRNG() belongs to the caller.
    cv::Mat noise(grey->size(), CV_16S);
    cv::RNG random(impl.noise_random());
    random.fill(noise, cv::RNG::NORMAL, 0, impl.camera.noise_sigma);
    cv::Mat sum;
    grey->convertTo(sum, CV_16S);
    sum += noise;
    sum.convertTo(*grey, CV_8U);
  }
  if (colour != nullptr) {
    cv::Mat bgr;
    cv::cvtColor(impl.rgba, bgr, cv::COLOR_RGBA2BGR);
    cv::flip(bgr, *colour, 0);
  }
  return Status::Ok();
}

}  // namespace retrace::sim
