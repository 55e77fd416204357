#include "retrace/sim/renderer.h"

#define GL_GLEXT_PROTOTYPES
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/gl.h>
#include <GL/glext.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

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
    base = mix(base, vec3(0.92), smoothstep(35.0, 55.0, world.z));  // snow caps
  } else if (kind.x < 1.5) {     // rock
    base = vec3(0.58, 0.55, 0.52) * kind.y;
  } else if (kind.x < 2.5) {     // trunk
    base = vec3(0.38, 0.27, 0.16) * kind.y;
  } else {                       // crown
    base = vec3(0.14, 0.34, 0.13) * kind.y;
  }
  base *= 0.25 + 1.5 * detail;
  vec3 sun = normalize(vec3(0.4, 0.3, 0.85));
  vec3 lit = base * (0.35 + 0.75 * max(dot(n, sun), 0.0));
  vec3 sky = vec3(0.62, 0.74, 0.9);
  float fog = 1.0 - exp(-distance_m / 420.0);
  colour = vec4(mix(lit, sky, fog), 1.0);
}
)glsl";

// A tiling multi-octave value-noise texture, one independent noise per
// channel, drawn from the world's seed.
std::vector<std::uint8_t> NoiseTexture(int side, std::uint64_t seed) {
  std::vector<std::uint8_t> pixels(static_cast<std::size_t>(side) * side * 4);
  std::mt19937_64 random(seed);
  for (int channel = 0; channel < 4; ++channel) {
    std::vector<double> sum(static_cast<std::size_t>(side) * side, 0.0);
    double amplitude = 1, norm = 0;
    for (int cells = 4; cells <= side / 2; cells *= 2) {
      std::vector<double> lattice(static_cast<std::size_t>(cells) * cells);
      std::uniform_real_distribution<double> unit(0, 1);
      for (double& v : lattice) v = unit(random);
      for (int y = 0; y < side; ++y) {
        for (int x = 0; x < side; ++x) {
          const double fx = static_cast<double>(x) * cells / side, fy = static_cast<double>(y) * cells / side;
          const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
          const double tx = fx - x0, ty = fy - y0;
          const double sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
          auto at = [&](int i, int j) { return lattice[static_cast<std::size_t>((j % cells) * cells + (i % cells))]; };
          const double top = at(x0, y0) + sx * (at(x0 + 1, y0) - at(x0, y0));
          const double bottom = at(x0, y0 + 1) + sx * (at(x0 + 1, y0 + 1) - at(x0, y0 + 1));
          sum[static_cast<std::size_t>(y) * side + x] += amplitude * (top + sy * (bottom - top));
        }
      }
      norm += amplitude;
      amplitude *= 0.6;
    }
    // Stretch to the full range so the texture has contrast.
    double low = 1e9, high = -1e9;
    for (double v : sum) {
      low = std::min(low, v);
      high = std::max(high, v);
    }
    for (std::size_t i = 0; i < sum.size(); ++i) {
      pixels[4 * i + static_cast<std::size_t>(channel)] =
          static_cast<std::uint8_t>(std::clamp(255.0 * (sum[i] - low) / (high - low), 0.0, 255.0));
    }
    (void)norm;
  }
  return pixels;
}

struct Vertex {
  float x, y, z, nx, ny, nz, kind, shade;
};

void AddTriangle(std::vector<Vertex>* v, const Vec3& a, const Vec3& b, const Vec3& c, float kind, float shade) {
  const double ux = b.x - a.x, uy = b.y - a.y, uz = b.z - a.z;
  const double wx = c.x - a.x, wy = c.y - a.y, wz = c.z - a.z;
  double nx = uy * wz - uz * wy, ny = uz * wx - ux * wz, nz = ux * wy - uy * wx;
  const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
  if (len > 0) {
    nx /= len;
    ny /= len;
    nz /= len;
  }
  for (const Vec3* p : {&a, &b, &c}) {
    v->push_back({static_cast<float>(p->x), static_cast<float>(p->y), static_cast<float>(p->z),
                  static_cast<float>(nx), static_cast<float>(ny), static_cast<float>(nz), kind, shade});
  }
}

void AddQuad(std::vector<Vertex>* v, const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d, float kind,
             float shade) {
  AddTriangle(v, a, b, c, kind, shade);
  AddTriangle(v, a, c, d, kind, shade);
}

struct Geometry {
  std::vector<Vertex> vertices;
  std::vector<std::uint32_t> indices;
};

// The terrain is an indexed grid with smooth normals, so llvmpipe shades
// each vertex once; rocks and trees are appended as plain triangles.
Geometry BuildGeometry(const World& world) {
  Geometry g;
  const double size = world.options().size_m;
  constexpr int kGrid = 160;
  const double step = size / kGrid;
  auto height = [&](int i, int j) { return world.TerrainHeight(-size / 2 + i * step, -size / 2 + j * step); };
  for (int j = 0; j <= kGrid; ++j) {
    for (int i = 0; i <= kGrid; ++i) {
      const double dx = height(i + 1, j) - height(i - 1, j), dy = height(i, j + 1) - height(i, j - 1);
      const double nx = -dx / (2 * step), ny = -dy / (2 * step), length = std::sqrt(nx * nx + ny * ny + 1);
      g.vertices.push_back({static_cast<float>(-size / 2 + i * step), static_cast<float>(-size / 2 + j * step),
                            static_cast<float>(height(i, j)), static_cast<float>(nx / length),
                            static_cast<float>(ny / length), static_cast<float>(1 / length), 0, 1});
    }
  }
  for (int j = 0; j < kGrid; ++j) {
    for (int i = 0; i < kGrid; ++i) {
      const auto v = static_cast<std::uint32_t>(j * (kGrid + 1) + i);
      const auto up = v + static_cast<std::uint32_t>(kGrid + 1);
      for (std::uint32_t k : {v, v + 1, up + 1, v, up + 1, up}) g.indices.push_back(k);
    }
  }
  std::vector<Vertex> objects;
  for (const Box& b : world.rocks()) {
    const double c = std::cos(b.yaw_deg * M_PI / 180), s = std::sin(b.yaw_deg * M_PI / 180);
    auto corner = [&](double sx, double sy, double sz) {
      const double lx = sx * b.half_size.x, ly = sy * b.half_size.y;
      return Vec3{b.centre.x + c * lx - s * ly, b.centre.y + s * lx + c * ly, b.centre.z + sz * b.half_size.z};
    };
    const std::array<Vec3, 8> k = {corner(-1, -1, -1), corner(1, -1, -1), corner(1, 1, -1), corner(-1, 1, -1),
                                   corner(-1, -1, 1),  corner(1, -1, 1),  corner(1, 1, 1),  corner(-1, 1, 1)};
    AddQuad(&objects, k[4], k[5], k[6], k[7], 1, b.shade);  // top
    AddQuad(&objects, k[0], k[1], k[5], k[4], 1, b.shade);
    AddQuad(&objects, k[1], k[2], k[6], k[5], 1, b.shade);
    AddQuad(&objects, k[2], k[3], k[7], k[6], 1, b.shade);
    AddQuad(&objects, k[3], k[0], k[4], k[7], 1, b.shade);
  }
  constexpr int kSides = 10;
  for (const Tree& t : world.trees()) {
    const double trunk = t.height * 0.3, trunk_radius = t.radius * 0.18;
    for (int k = 0; k < kSides; ++k) {
      const double a0 = 2 * M_PI * k / kSides, a1 = 2 * M_PI * (k + 1) / kSides;
      auto ring = [&](double a, double r, double z) {
        return Vec3{t.base.x + r * std::sin(a), t.base.y + r * std::cos(a), t.base.z + z};
      };
      AddQuad(&objects, ring(a0, trunk_radius, 0), ring(a1, trunk_radius, 0), ring(a1, trunk_radius, trunk),
              ring(a0, trunk_radius, trunk), 2, t.shade);
      AddTriangle(&objects, ring(a0, t.radius, trunk), ring(a1, t.radius, trunk),
                  Vec3{t.base.x, t.base.y, t.base.z + t.height}, 3, t.shade);
    }
  }
  for (const Vertex& v : objects) {
    g.indices.push_back(static_cast<std::uint32_t>(g.vertices.size()));
    g.vertices.push_back(v);
  }
  return g;
}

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

}  // namespace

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
  GLsizei vertices = 0;
  GLint view_projection = -1, eye = -1;
  CameraOptions camera;
  double focal = 0;
  std::string name;
  cv::Mat rgba;
  std::mt19937_64 noise_random{11};

  ~Impl() {
    if (display == EGL_NO_DISPLAY) return;
    if (context != EGL_NO_CONTEXT) {
      eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context);
      glDeleteBuffers(1, &vbo);
      glDeleteBuffers(1, &ebo);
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

Status Renderer::Init(const World& world, const CameraOptions& camera) {
  Status status = camera.Check();
  if (!status.ok()) return status;
  impl_ = std::make_unique<Impl>();
  Impl& impl = *impl_;
  impl.camera = camera;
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
  const EGLint context_attributes[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3,
                                       EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                       EGL_NONE};
  impl.context = eglCreateContext(impl.display, configs > 0 ? config : EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT,
                                  context_attributes);
  if (impl.context == EGL_NO_CONTEXT ||
      !eglMakeCurrent(impl.display, EGL_NO_SURFACE, EGL_NO_SURFACE, impl.context)) {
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

  const Geometry geometry = BuildGeometry(world);
  impl.vertices = static_cast<GLsizei>(geometry.indices.size());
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
  for (GLuint a = 0; a < 3; ++a) glEnableVertexAttribArray(a);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex), reinterpret_cast<void*>(0));
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex), reinterpret_cast<void*>(3 * sizeof(float)));
  glVertexAttribPointer(2, 2, GL_FLOAT, GL_FALSE, sizeof(Vertex), reinterpret_cast<void*>(6 * sizeof(float)));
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

Status Renderer::Render(const CameraPose& pose, cv::Mat* grey, cv::Mat* colour) {
  Impl& impl = *impl_;
  if (impl.context == EGL_NO_CONTEXT) return Status::FailedPrecondition("simulator: Renderer::Init() first");
  eglMakeCurrent(impl.display, EGL_NO_SURFACE, EGL_NO_SURFACE, impl.context);
  const int w = impl.camera.width, h = impl.camera.height;
  // View: forward = compass heading, level; camera axes right, up, -forward.
  const double psi = pose.heading_deg * M_PI / 180;
  const cv::Vec3d forward(std::sin(psi), std::cos(psi), 0), up(0, 0, 1);
  const cv::Vec3d right = forward.cross(up);
  const cv::Vec3d eye(pose.position.x, pose.position.y, pose.position.z);
  const cv::Matx44d view(right[0], right[1], right[2], -right.dot(eye), up[0], up[1], up[2], -up.dot(eye),
                         -forward[0], -forward[1], -forward[2], forward.dot(eye), 0, 0, 0, 1);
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
  glClearColor(0.62f, 0.74f, 0.9f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glUseProgram(impl.program);
  glUniformMatrix4fv(impl.view_projection, 1, GL_FALSE, matrix);
  glUniform3f(impl.eye, static_cast<float>(eye[0]), static_cast<float>(eye[1]), static_cast<float>(eye[2]));
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, impl.texture);
  glBindVertexArray(impl.vao);
  glDrawElements(GL_TRIANGLES, impl.vertices, GL_UNSIGNED_INT, nullptr);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, impl.rgba.data);
  if (glGetError() != GL_NO_ERROR) return Status::Internal("simulator: OpenGL reported an error while rendering");
  cv::Mat flipped;
  cv::flip(impl.rgba, flipped, 0);  // OpenGL's rows start at the bottom
  cv::cvtColor(flipped, *grey, cv::COLOR_RGBA2GRAY);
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
  if (colour != nullptr) cv::cvtColor(flipped, *colour, cv::COLOR_RGBA2BGR);
  return Status::Ok();
}

}  // namespace retrace::sim
