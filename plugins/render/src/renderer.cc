#include "pliant/render/renderer.h"

// libOSMesa exports every OpenGL entry point itself, so prototypes are all we need.
#define GL_GLEXT_PROTOTYPES 1
#include <GL/gl.h>
#include <GL/glext.h>
#include <GL/osmesa.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#include "pliant/render/legend.h"
#include "primitives_internal.h"

namespace pliant::render {
namespace {

using internal::CpuMesh;

// Shaders work in the camera frame C of camera.h (OpenCV axes).
constexpr const char* kVertexShader = R"(#version 330 core
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec3 a_color;
layout(location = 3) in float a_scalar;
uniform mat4 u_camera_from_object;
uniform mat3 u_normal_camera_from_object;
uniform mat4 u_clip_from_camera;
uniform float u_point_size;
out vec3 v_position_C;
out vec3 v_normal_C;
out vec3 v_color;
out float v_scalar;
invariant gl_Position;  // the same depth whichever program draws a surface
void main() {
  vec4 p_C = u_camera_from_object * vec4(a_position, 1.0);
  v_position_C = p_C.xyz;
  v_normal_C = u_normal_camera_from_object * a_normal;
  v_color = a_color;
  v_scalar = a_scalar;
  gl_PointSize = u_point_size;
  gl_Position = u_clip_from_camera * p_C;
}
)";

constexpr const char* kColorFragmentShader = R"(#version 330 core
in vec3 v_position_C;
in vec3 v_normal_C;
in vec3 v_color;
in float v_scalar;
uniform int u_lit;
uniform int u_use_scalar;
uniform vec2 u_range;
uniform sampler2D u_colormap;
layout(location = 0) out vec4 o_color;
// Camera frame: -y is up in the image, -z points back towards the viewer.
const vec3 kKey = normalize(vec3(-0.45, -0.6, -1.0));
const vec3 kFill = normalize(vec3(0.7, 0.1, -1.0));
void main() {
  vec3 base = v_color;
  if (u_use_scalar != 0) {
    float t = clamp((v_scalar - u_range.x) / (u_range.y - u_range.x), 0.0, 1.0);
    base = texture(u_colormap, vec2((t * 255.0 + 0.5) / 256.0, 0.5)).rgb;
  }
  if (u_lit == 0) {
    o_color = vec4(base, 1.0);
    return;
  }
  vec3 n = v_normal_C;
  if (dot(n, n) < 1e-20) n = cross(dFdx(v_position_C), dFdy(v_position_C));
  n = normalize(n);
  vec3 to_eye = normalize(-v_position_C);
  if (dot(n, to_eye) < 0.0) n = -n;  // two-sided
  float diffuse = 0.62 * max(dot(n, kKey), 0.0) + 0.22 * max(dot(n, kFill), 0.0);
  float specular = 0.15 * pow(max(dot(n, normalize(kKey + to_eye)), 0.0), 40.0);
  o_color = vec4(min(base * (0.24 + diffuse) + vec3(specular), vec3(1.0)), 1.0);
}
)";

// Depth and IDs go to one RG32F target: r = eye-space z, g = triangle index + 1 of the target
// surface (0 for everything else), exact in float32 below 2^24. The target surface is drawn
// through a pass-through geometry shader that forwards gl_PrimitiveIDIn: softpipe (Mesa 22)
// draws nothing when a fragment shader reads gl_PrimitiveID without one, and mixing float and
// integer colour targets fails there too.
constexpr const char* kGeometryFragmentShader = R"(#version 330 core
in vec3 v_position_C;
layout(location = 0) out vec2 o_depth_id;
void main() { o_depth_id = vec2(v_position_C.z, 0.0); }
)";

constexpr const char* kIdGeometryShader = R"(#version 330 core
layout(triangles) in;
layout(triangle_strip, max_vertices = 3) out;
in vec3 v_position_C[];
out vec3 g_position_C;
void main() {
  for (int i = 0; i < 3; ++i) {
    g_position_C = v_position_C[i];
    gl_Position = gl_in[i].gl_Position;
    gl_PrimitiveID = gl_PrimitiveIDIn;
    EmitVertex();
  }
  EndPrimitive();
}
)";

constexpr const char* kIdFragmentShader = R"(#version 330 core
in vec3 g_position_C;
layout(location = 0) out vec2 o_depth_id;
void main() { o_depth_id = vec2(g_position_C.z, float(gl_PrimitiveID + 1)); }
)";

core::SourceLocation NoLocation() { return {}; }

void CheckGl(const char* where) {
  const GLenum error = glGetError();
  if (error != GL_NO_ERROR) {
    throw RenderError(core::StrCat("render: OpenGL error 0x", std::hex, error, " in ", where));
  }
}

GLuint CompileShader(GLenum type, const char* source) {
  const GLuint shader = glCreateShader(type);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048] = {0};
    glGetShaderInfoLog(shader, sizeof(log), nullptr, log);
    glDeleteShader(shader);
    throw RenderError(core::StrCat("render: shader compilation failed: ", log));
  }
  return shader;
}

GLuint LinkProgram(const char* vertex, const char* fragment, const char* geometry = nullptr) {
  const GLuint vs = CompileShader(GL_VERTEX_SHADER, vertex);
  const GLuint fs = CompileShader(GL_FRAGMENT_SHADER, fragment);
  const GLuint gs = geometry ? CompileShader(GL_GEOMETRY_SHADER, geometry) : 0;
  const GLuint program = glCreateProgram();
  glAttachShader(program, vs);
  glAttachShader(program, fs);
  if (gs) glAttachShader(program, gs);
  glLinkProgram(program);
  glDeleteShader(vs);
  glDeleteShader(fs);
  if (gs) glDeleteShader(gs);
  GLint ok = 0;
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048] = {0};
    glGetProgramInfoLog(program, sizeof(log), nullptr, log);
    glDeleteProgram(program);
    throw RenderError(core::StrCat("render: shader link failed: ", log));
  }
  return program;
}

Eigen::Matrix4f ToFloat(const Eigen::Matrix4d& m) { return m.cast<float>(); }

void Validate(const Scene& scene) {
  for (std::size_t c = 0; c < scene.clouds.size(); ++c) {
    const PointCloud& cloud = scene.clouds[c];
    PLIANT_CHECK_INPUT(cloud.colors.rows() == 0 || cloud.colors.rows() == cloud.points.rows(),
                       NoLocation(), "PointCloud ", c, ": expected one colour per point (",
                       cloud.points.rows(), ") or none, got ", cloud.colors.rows());
    PLIANT_CHECK_INPUT(cloud.points.allFinite(), NoLocation(), "PointCloud ", c,
                       ": points must be finite");
    PLIANT_CHECK_INPUT(cloud.point_size_px > 0.0f && cloud.point_size_px <= 64.0f, NoLocation(),
                       "PointCloud ", c, ": point_size_px = ", cloud.point_size_px,
                       " must be in (0, 64]");
  }
  for (std::size_t s = 0; s < scene.spheres.size(); ++s) {
    const Sphere& sphere = scene.spheres[s];
    PLIANT_CHECK_INPUT(
        std::isfinite(sphere.radius) && sphere.radius > 0.0 && sphere.center_W.allFinite(),
        NoLocation(), "Sphere ", s, ": radius = ", sphere.radius,
        " must be positive and the centre finite");
  }
  for (std::size_t a = 0; a < scene.arrows.size(); ++a) {
    const Arrow& arrow = scene.arrows[a];
    PLIANT_CHECK_INPUT(
        arrow.tail_W.allFinite() && arrow.vector_W.allFinite() && arrow.vector_W.norm() > 0.0,
        NoLocation(), "Arrow ", a, ": vector must be finite and nonzero");
    PLIANT_CHECK_INPUT(std::isfinite(arrow.shaft_radius) && arrow.shaft_radius > 0.0, NoLocation(),
                       "Arrow ", a, ": shaft_radius = ", arrow.shaft_radius, " must be positive");
  }
  for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
    const MeshInstance& instance = scene.meshes[m];
    PLIANT_CHECK_INPUT(instance.mesh != nullptr, NoLocation(), "MeshInstance ", m, ": has no mesh");
    const std::string what = core::StrCat("MeshInstance ", m);
    ValidateTriangles(instance.mesh->vertices_B, instance.mesh->triangles, what.c_str());
    PLIANT_CHECK_INPUT(instance.mesh->normals_B.rows() == 0 ||
                           instance.mesh->normals_B.rows() == instance.mesh->vertices_B.rows(),
                       NoLocation(), what, ": expected one normal per vertex (",
                       instance.mesh->vertices_B.rows(), ") or none, got ",
                       instance.mesh->normals_B.rows());
    const Eigen::Matrix3d R = instance.X_WB.linear();
    PLIANT_CHECK_INPUT(instance.X_WB.matrix().allFinite() &&
                           (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-6,
                       NoLocation(), what, ": pose X_WB must be a finite rigid transform");
  }
  for (std::size_t p = 0; p < scene.planes.size(); ++p) {
    const SupportPlane& plane = scene.planes[p];
    PLIANT_CHECK_INPUT(
        plane.point_W.allFinite() && plane.normal_W.allFinite() && plane.normal_W.norm() > 1e-12,
        NoLocation(), "SupportPlane ", p, ": point and nonzero normal required");
    PLIANT_CHECK_INPUT(plane.half_size > 0.0 && plane.cell_size > 0.0 &&
                           plane.half_size / plane.cell_size <= 1000.0,
                       NoLocation(), "SupportPlane ", p, ": half_size = ", plane.half_size,
                       " and cell_size = ", plane.cell_size,
                       " must be positive, with at most 2000 cells a side");
  }
}

}  // namespace

struct Renderer::Impl {
  OSMesaContext context = nullptr;
  std::array<unsigned char, 4> default_buffer{};  // 1x1: all drawing goes to our framebuffers
  RendererOptions options;
  int samples = 1;

  GLuint color_program = 0, geometry_program = 0, id_program = 0;
  GLuint vao = 0, position_vbo = 0, normal_vbo = 0, color_vbo = 0, scalar_vbo = 0, ebo = 0;
  std::array<GLuint, 3> colormap_textures{};

  int fb_width = 0, fb_height = 0;
  GLuint ms_fbo = 0, ms_color = 0, ms_depth = 0;          // multisampled colour pass
  GLuint color_fbo = 0, color_rb = 0, color_depth = 0;    // single-sample / resolve target
  GLuint geo_fbo = 0, geo_depth_rb = 0, geo_zbuffer = 0;  // depth + IDs
  // Read-back scratch of the depth/ID pass, kept between renders: a fresh 640x480 buffer per
  // render costs ~600 page faults (glibc returns such blocks to the kernel on free), about
  // 3/4 of a calibration's visibility time.
  std::vector<float> depth_id;
  std::vector<std::uint32_t> ids;
  std::vector<int> incident_start, incident, incident_fill;

  void MakeCurrent() {
    if (!OSMesaMakeCurrent(context, default_buffer.data(), GL_UNSIGNED_BYTE, 1, 1)) {
      throw RenderError("render: OSMesaMakeCurrent failed");
    }
  }

  void CreateResources() {
    color_program = LinkProgram(kVertexShader, kColorFragmentShader);
    geometry_program = LinkProgram(kVertexShader, kGeometryFragmentShader);
    id_program = LinkProgram(kVertexShader, kIdFragmentShader, kIdGeometryShader);
    glGenVertexArrays(1, &vao);
    glBindVertexArray(vao);
    GLuint buffers[5];
    glGenBuffers(5, buffers);
    position_vbo = buffers[0];
    normal_vbo = buffers[1];
    color_vbo = buffers[2];
    scalar_vbo = buffers[3];
    ebo = buffers[4];
    glGenTextures(3, colormap_textures.data());
    const ColorMap maps[3] = {ColorMap::kViridis, ColorMap::kJet, ColorMap::kGray};
    for (int m = 0; m < 3; ++m) {
      std::array<unsigned char, 256 * 3> texels;
      for (int i = 0; i < 256; ++i) {
        const Color c = EvaluateColorMap(maps[m], i / 255.0);
        for (int k = 0; k < 3; ++k) texels[3 * i + k] = (unsigned char)std::lround(255 * c[k]);
      }
      glBindTexture(GL_TEXTURE_2D, colormap_textures[m]);
      glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
      glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, 256, 1, 0, GL_RGB, GL_UNSIGNED_BYTE, texels.data());
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    }
    GLint max_samples = 1;
    glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
    samples = std::clamp(options.msaa_samples, 1, std::max(1, int(max_samples)));
    glEnable(GL_PROGRAM_POINT_SIZE);
    CheckGl("creating renderer resources");
  }

  static GLuint MakeRenderbuffer(GLenum format, int samples, int width, int height) {
    GLuint rb = 0;
    glGenRenderbuffers(1, &rb);
    glBindRenderbuffer(GL_RENDERBUFFER, rb);
    if (samples > 1) {
      glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, format, width, height);
    } else {
      glRenderbufferStorage(GL_RENDERBUFFER, format, width, height);
    }
    return rb;
  }

  static void CheckFramebuffer(const char* what) {
    const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
    if (status != GL_FRAMEBUFFER_COMPLETE) {
      throw RenderError(core::StrCat("render: ", what, " framebuffer incomplete (status 0x",
                                     std::hex, status, ")"));
    }
  }

  void DeleteFramebuffers() {
    const GLuint fbos[3] = {ms_fbo, color_fbo, geo_fbo};
    glDeleteFramebuffers(3, fbos);
    const GLuint rbs[6] = {ms_color, ms_depth, color_rb, color_depth, geo_depth_rb, geo_zbuffer};
    glDeleteRenderbuffers(6, rbs);
    ms_fbo = ms_color = ms_depth = color_fbo = color_rb = color_depth = 0;
    geo_fbo = geo_depth_rb = geo_zbuffer = 0;
  }

  void EnsureFramebuffers(int width, int height) {
    if (width == fb_width && height == fb_height) return;
    DeleteFramebuffers();
    fb_width = width;
    fb_height = height;
    if (samples > 1) {
      glGenFramebuffers(1, &ms_fbo);
      glBindFramebuffer(GL_FRAMEBUFFER, ms_fbo);
      ms_color = MakeRenderbuffer(GL_RGBA8, samples, width, height);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, ms_color);
      ms_depth = MakeRenderbuffer(GL_DEPTH_COMPONENT24, samples, width, height);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, ms_depth);
      CheckFramebuffer("multisampled colour");
    }
    glGenFramebuffers(1, &color_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, color_fbo);
    color_rb = MakeRenderbuffer(GL_RGBA8, 1, width, height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color_rb);
    color_depth = MakeRenderbuffer(GL_DEPTH_COMPONENT24, 1, width, height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, color_depth);
    CheckFramebuffer("colour");
    glGenFramebuffers(1, &geo_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, geo_fbo);
    geo_depth_rb = MakeRenderbuffer(GL_RG32F, 1, width, height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, geo_depth_rb);
    geo_zbuffer = MakeRenderbuffer(GL_DEPTH_COMPONENT32F, 1, width, height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, geo_zbuffer);
    CheckFramebuffer("depth/ID");
    CheckGl("allocating framebuffers");
  }

  // Uploads `mesh` and draws it with the bound program. `X_CO` maps object to camera frame.
  void Draw(const CpuMesh& mesh, const Eigen::Isometry3d& X_CO, GLuint program, const Color& color,
            bool points) {
    if (mesh.vertex_count() == 0) return;
    const Eigen::Matrix4f camera_from_object = ToFloat(X_CO.matrix());
    const Eigen::Matrix3f normal_matrix = X_CO.linear().inverse().transpose().cast<float>();
    glUniformMatrix4fv(glGetUniformLocation(program, "u_camera_from_object"), 1, GL_FALSE,
                       camera_from_object.data());
    glUniformMatrix3fv(glGetUniformLocation(program, "u_normal_camera_from_object"), 1, GL_FALSE,
                       normal_matrix.data());
    auto attribute = [](GLuint location, GLuint vbo, const std::vector<float>& data, int size) {
      glBindBuffer(GL_ARRAY_BUFFER, vbo);
      glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(data.size() * sizeof(float)), data.data(),
                   GL_STREAM_DRAW);
      glVertexAttribPointer(location, size, GL_FLOAT, GL_FALSE, 0, nullptr);
      glEnableVertexAttribArray(location);
    };
    attribute(0, position_vbo, mesh.positions, 3);
    attribute(1, normal_vbo, mesh.normals, 3);
    if (mesh.colors.size() == mesh.positions.size()) {
      attribute(2, color_vbo, mesh.colors, 3);
    } else {
      glDisableVertexAttribArray(2);
      glVertexAttrib3f(2, color[0], color[1], color[2]);
    }
    if (mesh.scalars.size() == mesh.vertex_count()) {
      attribute(3, scalar_vbo, mesh.scalars, 1);
    } else {
      glDisableVertexAttribArray(3);
      glVertexAttrib1f(3, 0.0f);
    }
    if (points) {
      glDrawArrays(GL_POINTS, 0, GLsizei(mesh.vertex_count()));
    } else {
      glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ebo);
      glBufferData(GL_ELEMENT_ARRAY_BUFFER, GLsizeiptr(mesh.indices.size() * 4),
                   mesh.indices.data(), GL_STREAM_DRAW);
      glDrawElements(GL_TRIANGLES, GLsizei(mesh.indices.size()), GL_UNSIGNED_INT, nullptr);
    }
  }

  void SetCommonUniforms(GLuint program, const Camera& camera) {
    glUseProgram(program);
    const Eigen::Matrix4f P = ToFloat(camera.ClipFromCamera());
    glUniformMatrix4fv(glGetUniformLocation(program, "u_clip_from_camera"), 1, GL_FALSE, P.data());
    glUniform1f(glGetUniformLocation(program, "u_point_size"), 1.0f);
  }

  // Draws every drawable with `program`. `surface_hook(index)` runs before surface `index` is
  // drawn: it sets per-surface uniforms and returns the program to draw that surface with
  // (uniforms of both already set). `lit(bool)` switches lighting for the colour program.
  template <typename SurfaceHook, typename LitHook>
  void DrawScene(const Scene& scene, const Camera& camera, GLuint program,
                 SurfaceHook&& surface_hook, LitHook&& lit) {
    const Eigen::Isometry3d X_CW = camera.X_CW();
    const GLint point_size = glGetUniformLocation(program, "u_point_size");
    lit(true);
    for (const SupportPlane& plane : scene.planes) {
      Draw(internal::PlaneMesh(plane), X_CW, program, plane.color_a, false);
    }
    for (const MeshInstance& instance : scene.meshes) {
      Draw(internal::RigidMesh(*instance.mesh), X_CW * instance.X_WB, program, instance.color,
           false);
    }
    for (const Sphere& sphere : scene.spheres) {
      Eigen::Isometry3d X_WS = Eigen::Isometry3d::Identity();
      X_WS.translation() = sphere.center_W;
      X_WS.linear() *= sphere.radius;
      Draw(internal::UnitSphere(), X_CW * X_WS, program, sphere.color, false);
    }
    for (const Arrow& arrow : scene.arrows) {
      const double length = arrow.vector_W.norm();
      Eigen::Isometry3d X_WA = Eigen::Isometry3d::Identity();
      X_WA.linear() =
          Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), arrow.vector_W / length)
              .toRotationMatrix();
      X_WA.translation() = arrow.tail_W;
      Draw(internal::ArrowAlongZ(length, arrow.shaft_radius), X_CW * X_WA, program, arrow.color,
           false);
    }
    for (std::size_t s = 0; s < scene.surfaces.size(); ++s) {
      const GLuint surface_program = surface_hook(s);
      if (surface_program != program) glUseProgram(surface_program);
      Draw(internal::SurfaceMesh(scene.surfaces[s]), X_CW, surface_program, scene.surfaces[s].color,
           false);
      if (surface_program != program) glUseProgram(program);
    }
    surface_hook(scene.surfaces.size());  // "no surface": reset per-surface state
    lit(false);
    for (const PointCloud& cloud : scene.clouds) {
      glUniform1f(point_size, cloud.point_size_px);
      Draw(internal::CloudMesh(cloud), X_CW, program, cloud.color, true);
    }
    glUniform1f(point_size, 1.0f);
  }

  // Renders depth and IDs (IDs for scene.surfaces[id_surface] only; pass SIZE_MAX for none)
  // and reads them back.
  void RenderGeometry(const Scene& scene, const Camera& camera, std::size_t id_surface,
                      DepthImage* depth, std::vector<std::uint32_t>* ids) {
    MakeCurrent();
    Validate(scene);
    const int w = camera.width(), h = camera.height();
    EnsureFramebuffers(w, h);
    glBindFramebuffer(GL_FRAMEBUFFER, geo_fbo);
    const GLenum buffer = GL_COLOR_ATTACHMENT0;
    glDrawBuffers(1, &buffer);
    glViewport(0, 0, w, h);
    const GLfloat zero_f[4] = {0, 0, 0, 0};
    glClearBufferfv(GL_COLOR, 0, zero_f);
    glClearDepth(1.0);
    glClear(GL_DEPTH_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_CULL_FACE);
    glDisable(GL_MULTISAMPLE);
    SetCommonUniforms(id_program, camera);
    SetCommonUniforms(geometry_program, camera);
    DrawScene(
        scene, camera, geometry_program,
        [&](std::size_t s) { return s == id_surface ? id_program : geometry_program; },
        [](bool) {});
    glPixelStorei(GL_PACK_ALIGNMENT, 4);
    depth_id.resize(std::size_t(w) * h * 2);
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    glReadPixels(0, 0, w, h, GL_RG, GL_FLOAT, depth_id.data());
    CheckGl("depth/ID render");
    if (depth) {
      depth->width = w;
      depth->height = h;
      depth->metres.resize(std::size_t(w) * h);
      for (std::size_t p = 0; p < depth->metres.size(); ++p) depth->metres[p] = depth_id[2 * p];
    }
    if (ids) {
      ids->resize(std::size_t(w) * h);
      for (std::size_t p = 0; p < ids->size(); ++p) {
        (*ids)[p] = static_cast<std::uint32_t>(depth_id[2 * p + 1]);
      }
    }
  }
};

Renderer::Renderer(RendererOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->options = options;
  const int attributes[] = {OSMESA_FORMAT,
                            OSMESA_RGBA,
                            OSMESA_DEPTH_BITS,
                            24,
                            OSMESA_STENCIL_BITS,
                            0,
                            OSMESA_ACCUM_BITS,
                            0,
                            OSMESA_PROFILE,
                            OSMESA_CORE_PROFILE,
                            OSMESA_CONTEXT_MAJOR_VERSION,
                            3,
                            OSMESA_CONTEXT_MINOR_VERSION,
                            3,
                            0};
  impl_->context = OSMesaCreateContextAttribs(attributes, nullptr);
  if (!impl_->context) {
    throw RenderError(
        "render: OSMesaCreateContextAttribs failed to create an OpenGL 3.3 core context "
        "(is libOSMesa from Mesa >= 12 with the llvmpipe or softpipe driver installed? "
        "GALLIUM_DRIVER may select one)");
  }
  try {
    impl_->MakeCurrent();
    impl_->CreateResources();
  } catch (...) {
    OSMesaDestroyContext(impl_->context);
    throw;
  }
}

Renderer::~Renderer() {
  if (impl_ && impl_->context) {
    // Deleting GL objects needs the context current; destroying the context frees them anyway.
    OSMesaDestroyContext(impl_->context);
  }
}

std::string Renderer::gl_description() const {
  impl_->MakeCurrent();
  const auto* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  const auto* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  return core::StrCat(renderer ? renderer : "?", ", ", version ? version : "?");
}

Image8 Renderer::RenderColor(const Scene& scene, const Camera& camera) {
  Impl& d = *impl_;
  d.MakeCurrent();
  Validate(scene);
  const int w = camera.width(), h = camera.height();
  d.EnsureFramebuffers(w, h);
  glBindFramebuffer(GL_FRAMEBUFFER, d.samples > 1 ? d.ms_fbo : d.color_fbo);
  const GLenum buffer = GL_COLOR_ATTACHMENT0;
  glDrawBuffers(1, &buffer);
  glViewport(0, 0, w, h);
  glClearColor(scene.background[0], scene.background[1], scene.background[2], 1.0f);
  glClearDepth(1.0);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_CULL_FACE);
  if (d.samples > 1) glEnable(GL_MULTISAMPLE);
  d.SetCommonUniforms(d.color_program, camera);
  const GLuint program = d.color_program;
  const GLint use_scalar = glGetUniformLocation(program, "u_use_scalar");
  const GLint range = glGetUniformLocation(program, "u_range");
  const GLint lit = glGetUniformLocation(program, "u_lit");
  glUniform1i(glGetUniformLocation(program, "u_colormap"), 0);
  glActiveTexture(GL_TEXTURE0);
  glUniform1i(use_scalar, 0);
  d.DrawScene(
      scene, camera, program,
      [&](std::size_t s) {
        const bool colored = s < scene.surfaces.size() && scene.surfaces[s].coloring();
        glUniform1i(use_scalar, colored ? 1 : 0);
        if (colored) {
          const ScalarColoring& coloring = *scene.surfaces[s].coloring();
          const auto [lo, hi] = coloring.ResolvedRange();
          glUniform2f(range, float(lo), float(hi));
          glBindTexture(GL_TEXTURE_2D, d.colormap_textures[int(coloring.map)]);
        }
        return program;
      },
      [&](bool on) { glUniform1i(lit, on ? 1 : 0); });
  if (d.samples > 1) {
    glBindFramebuffer(GL_READ_FRAMEBUFFER, d.ms_fbo);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, d.color_fbo);
    glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, d.color_fbo);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  std::vector<unsigned char> rgba(std::size_t(w) * h * 4);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
  CheckGl("colour render");
  // GL row j is image row v = j (see Camera::ClipFromCamera), so no flip.
  Image8 image(w, h, 3);
  for (std::size_t p = 0; p < std::size_t(w) * h; ++p) {
    std::memcpy(&image.pixels[3 * p], &rgba[4 * p], 3);
  }
  for (const TriangleSurface& surface : scene.surfaces) {
    if (surface.coloring() && surface.coloring()->show_legend) {
      const auto [lo, hi] = surface.coloring()->ResolvedRange();
      DrawLegend(image, surface.coloring()->map, lo, hi, {}, surface.coloring()->title);
      break;
    }
  }
  return image;
}

DepthImage Renderer::RenderDepth(const Scene& scene, const Camera& camera) {
  DepthImage depth;
  impl_->RenderGeometry(scene, camera, SIZE_MAX, &depth, nullptr);
  return depth;
}

Visibility Renderer::RenderVisibility(const Scene& scene, const Camera& camera,
                                      std::size_t surface_index, const VisibilityOptions& options) {
  Visibility result;
  RenderVisibility(scene, camera, surface_index, options, &result);
  return result;
}

void Renderer::RenderVisibility(const Scene& scene, const Camera& camera, std::size_t surface_index,
                                const VisibilityOptions& options, Visibility* out) {
  PLIANT_CHECK_INPUT(surface_index < scene.surfaces.size(), NoLocation(),
                     "RenderVisibility: surface index ", surface_index,
                     " out of range (the scene has ", scene.surfaces.size(), " surfaces)");
  PLIANT_CHECK_INPUT(options.depth_tolerance >= 0.0 && options.neighbourhood_px >= 0, NoLocation(),
                     "RenderVisibility: depth_tolerance = ", options.depth_tolerance,
                     " and neighbourhood_px = ", options.neighbourhood_px, " must be >= 0");
  PLIANT_CHECK_INPUT(scene.surfaces[surface_index].triangle_count() < (1 << 24), NoLocation(),
                     "RenderVisibility: surface ", surface_index, " has ",
                     scene.surfaces[surface_index].triangle_count(),
                     " triangles; at most 2^24 - 1 are supported");
  Visibility& result = *out;
  std::vector<std::uint32_t>& ids = impl_->ids;
  impl_->RenderGeometry(scene, camera, surface_index, &result.depth, &ids);
  const TriangleSurface& surface = scene.surfaces[surface_index];
  const int w = camera.width(), h = camera.height();
  const int triangle_count = surface.triangle_count();
  result.triangle_pixels.assign(triangle_count, 0);
  result.triangle_at_pixel.resize(ids.size());
  for (std::size_t p = 0; p < ids.size(); ++p) {
    if (ids[p] == 0) {
      result.triangle_at_pixel[p] = -1;
      continue;
    }
    const int t = int(ids[p]) - 1;
    PLIANT_ASSERT(t < triangle_count, "ID render produced triangle ", t);
    result.triangle_at_pixel[p] = t;
    ++result.triangle_pixels[t];
  }
  result.triangles.resize(triangle_count);
  for (int t = 0; t < triangle_count; ++t) result.triangles[t] = result.triangle_pixels[t] > 0;

  // Vertex -> incident triangles (CSR).
  const Triangles& f = surface.triangles();
  const int vertex_count = surface.vertex_count();
  std::vector<int>& start = impl_->incident_start;
  std::vector<int>& incident = impl_->incident;
  std::vector<int>& fill = impl_->incident_fill;
  start.assign(vertex_count + 1, 0);
  incident.resize(std::size_t(3) * triangle_count);
  for (int t = 0; t < triangle_count; ++t) {
    for (int k = 0; k < 3; ++k) ++start[f(t, k) + 1];
  }
  for (int v = 0; v < vertex_count; ++v) start[v + 1] += start[v];
  fill.assign(start.begin(), start.end() - 1);
  for (int t = 0; t < triangle_count; ++t) {
    for (int k = 0; k < 3; ++k) incident[fill[f(t, k)]++] = t;
  }
  const Eigen::Isometry3d X_CW = camera.X_CW();
  result.vertices.assign(vertex_count, false);
  for (int v = 0; v < vertex_count; ++v) {
    const Eigen::Vector3d p_C = X_CW * Eigen::Vector3d(surface.vertices().row(v).transpose());
    if (p_C.z() < camera.clip().near || p_C.z() > camera.clip().far) continue;
    const Eigen::Vector2d uv = camera.Project(p_C);
    const int i = int(std::floor(uv.x() + 0.5)), j = int(std::floor(uv.y() + 0.5));
    if (i < 0 || j < 0 || i >= w || j >= h) continue;
    const float seen = result.depth.at(i, j);
    bool visible = seen == 0.0f || p_C.z() <= seen + options.depth_tolerance;
    const int r = options.neighbourhood_px;
    for (int jj = std::max(0, j - r); !visible && jj <= std::min(h - 1, j + r); ++jj) {
      for (int ii = std::max(0, i - r); !visible && ii <= std::min(w - 1, i + r); ++ii) {
        const int t = result.triangle_at_pixel[std::size_t(jj) * w + ii];
        if (t < 0) continue;
        for (int k = start[v]; k < start[v + 1]; ++k) visible = visible || incident[k] == t;
      }
    }
    result.vertices[v] = visible;
  }
}

}  // namespace pliant::render
