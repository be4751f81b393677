#include "gl_scene.hpp"

#include <stdexcept>

#include "bbw/render.hpp"

namespace bbw::view {

namespace {

// Texels per handle in the transform buffer: the three rows of the affine map [A | t],
// then the unit dual quaternion (q0, qe) of its rigid part (used by DQS).
constexpr int kTexelsPerHandle = 5;

const char* kVertexShader = R"(#version 330 core
layout(location = 0) in vec3 a_rest;
layout(location = 1) in vec3 a_posed;
layout(location = 2) in vec2 a_uv;
layout(location = 3) in ivec4 a_j0;
layout(location = 4) in ivec4 a_j1;
layout(location = 5) in vec4 a_w0;
layout(location = 6) in vec4 a_w1;
layout(location = 7) in float a_s;
layout(location = 8) in vec3 a_c;
uniform mat4 u_mvp;
uniform int u_mode;  // 0 rest, 1 posed on the CPU, 2 LBS, 3 DQS
uniform samplerBuffer u_T;
out vec3 v_pos;
out vec2 v_uv;
out float v_s;
out vec3 v_c;

vec3 lbs(vec3 x) {
  vec4 r0 = vec4(0.0), r1 = vec4(0.0), r2 = vec4(0.0);
  for (int s = 0; s < 8; ++s) {
    int j = s < 4 ? a_j0[s] : a_j1[s - 4];
    float w = s < 4 ? a_w0[s] : a_w1[s - 4];
    r0 += w * texelFetch(u_T, 5 * j + 0);
    r1 += w * texelFetch(u_T, 5 * j + 1);
    r2 += w * texelFetch(u_T, 5 * j + 2);
  }
  vec4 h = vec4(x, 1.0);
  return vec3(dot(r0, h), dot(r1, h), dot(r2, h));
}

// Kavan et al. 2008: blend the dual quaternions, signs against the largest weight's
// (slot 0), normalise by the real part's length.
vec3 dqs(vec3 x) {
  vec4 pivot = texelFetch(u_T, 5 * a_j0[0] + 3);
  vec4 b0 = vec4(0.0), be = vec4(0.0);
  for (int s = 0; s < 8; ++s) {
    int j = s < 4 ? a_j0[s] : a_j1[s - 4];
    float w = s < 4 ? a_w0[s] : a_w1[s - 4];
    vec4 q0 = texelFetch(u_T, 5 * j + 3);
    vec4 qe = texelFetch(u_T, 5 * j + 4);
    float sgn = dot(q0, pivot) >= 0.0 ? 1.0 : -1.0;
    b0 += w * sgn * q0;
    be += w * sgn * qe;
  }
  float n = length(b0);
  vec4 c0 = b0 / n, ce = be / n;
  vec3 v = c0.xyz;
  return x + 2.0 * cross(v, cross(v, x) + c0.w * x) +
         2.0 * (c0.w * ce.xyz - ce.w * v + cross(v, ce.xyz));
}

void main() {
  vec3 p = a_rest;
  if (u_mode == 1) p = a_posed;
  else if (u_mode == 2) p = lbs(a_rest);
  else if (u_mode == 3) p = dqs(a_rest);
  v_pos = p;
  v_uv = a_uv;
  v_s = a_s;
  v_c = a_c;
  gl_Position = u_mvp * vec4(p, 1.0);
}
)";

const char* kFragmentShader = R"(#version 330 core
in vec3 v_pos;
in vec2 v_uv;
in float v_s;
in vec3 v_c;
uniform int u_colour;  // 0 plain, 1 weight (colour map, isolines every 0.1), 2 blend
uniform bool u_textured;
uniform bool u_shaded;
uniform bool u_wire;
uniform vec3 u_base;
uniform vec3 u_light;
uniform sampler2D u_picture;
uniform sampler2D u_colormap;
out vec4 o_colour;

void main() {
  if (u_wire) {
    o_colour = vec4(0.08, 0.08, 0.1, 1.0);
    return;
  }
  vec4 c = vec4(u_base, 1.0);
  if (u_textured) {
    c = texture(u_picture, v_uv);
    if (c.a < 0.5) discard;
    c.a = 1.0;
  }
  if (u_colour == 1) {
    float s = clamp(v_s, 0.0, 1.0);
    vec3 m = texture(u_colormap, vec2(s, 0.5)).rgb;
    float t = s * 10.0;
    float d = abs(fract(t - 0.5) - 0.5) / max(fwidth(t), 1e-6);
    // Isolines at 0.1 ... 0.9 only (not where the weight is 0 or 1 up to rounding).
    float line = (s > 0.05 && s < 0.95) ? 1.0 - smoothstep(0.5, 1.5, d) : 0.0;
    m = mix(m, vec3(0.05), 0.85 * line);
    c.rgb = u_textured ? mix(c.rgb, m, 0.75) : m;
  } else if (u_colour == 2) {
    c.rgb = u_textured ? mix(c.rgb, v_c, 0.6) : v_c;
  }
  if (u_shaded) {
    vec3 n = normalize(cross(dFdx(v_pos), dFdy(v_pos)));
    c.rgb *= 0.25 + 0.75 * abs(dot(n, u_light));
  }
  o_colour = c;
}
)";

const char* kQuadVertex = R"(#version 330 core
layout(location = 0) in vec4 a_xyuv;
uniform mat4 u_mvp;
out vec2 v_uv;
void main() {
  v_uv = a_xyuv.zw;
  gl_Position = u_mvp * vec4(a_xyuv.xy, 0.0, 1.0);
}
)";
const char* kQuadFragment = R"(#version 330 core
in vec2 v_uv;
uniform sampler2D u_picture;
out vec4 o_colour;
void main() {
  vec4 c = texture(u_picture, v_uv);
  if (c.a < 0.5) discard;
  o_colour = vec4(c.rgb, 1.0);
}
)";

GLuint compile(GLenum type, const char* src) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("shader: ") + log);
  }
  return s;
}

GLuint link(const char* vs, const char* fs) {
  const GLuint p = glCreateProgram();
  const GLuint v = compile(GL_VERTEX_SHADER, vs), f = compile(GL_FRAGMENT_SHADER, fs);
  glAttachShader(p, v);
  glAttachShader(p, f);
  glLinkProgram(p);
  glDeleteShader(v);
  glDeleteShader(f);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetProgramInfoLog(p, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("shader program: ") + log);
  }
  return p;
}

void upload(GLuint vbo, const void* data, std::size_t bytes) {
  glBindBuffer(GL_ARRAY_BUFFER, vbo);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(bytes), data, GL_DYNAMIC_DRAW);
}

void float_attribute(GLuint loc, GLuint vbo, int size, int stride_floats, int offset_floats) {
  glBindBuffer(GL_ARRAY_BUFFER, vbo);
  glEnableVertexAttribArray(loc);
  glVertexAttribPointer(loc, size, GL_FLOAT, GL_FALSE, stride_floats * 4,
                        reinterpret_cast<const void*>(static_cast<std::size_t>(offset_floats) * 4));
}

}  // namespace

GlScene::GlScene() {
  program_ = link(kVertexShader, kFragmentShader);
  quad_program_ = link(kQuadVertex, kQuadFragment);
  glGenVertexArrays(1, &vao_);
  GLuint buffers[8];
  glGenBuffers(8, buffers);
  ibo_ = buffers[0];
  vbo_rest_ = buffers[1];
  vbo_posed_ = buffers[2];
  vbo_uv_ = buffers[3];
  vbo_j_ = buffers[4];
  vbo_w_ = buffers[5];
  vbo_s_ = buffers[6];
  vbo_c_ = buffers[7];
  glGenBuffers(1, &tbo_);
  glGenTextures(1, &tbo_tex_);
  glGenVertexArrays(1, &quad_vao_);
  glGenBuffers(1, &quad_vbo_);
  // The library's colour map as a 256-texel lookup table.
  std::vector<std::uint8_t> lut(256 * 3);
  for (int i = 0; i < 256; ++i) colormap(i / 255.0, &lut[static_cast<std::size_t>(3 * i)]);
  glGenTextures(1, &colormap_tex_);
  glBindTexture(GL_TEXTURE_2D, colormap_tex_);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, 256, 1, 0, GL_RGB, GL_UNSIGNED_BYTE, lut.data());
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glGenTextures(1, &picture_tex_);
  set_pose(Pose(1, Eigen::Affine3d::Identity()));
}

GlScene::~GlScene() {
  const GLuint buffers[] = {ibo_,   vbo_rest_, vbo_posed_, vbo_uv_, vbo_j_,
                            vbo_w_, vbo_s_,    vbo_c_,     tbo_,    quad_vbo_};
  glDeleteBuffers(static_cast<GLsizei>(std::size(buffers)), buffers);
  const GLuint textures[] = {tbo_tex_, colormap_tex_, picture_tex_};
  glDeleteTextures(3, textures);
  glDeleteVertexArrays(1, &vao_);
  glDeleteVertexArrays(1, &quad_vao_);
  glDeleteProgram(program_);
  glDeleteProgram(quad_program_);
}

std::string GlScene::renderer() const {
  const char* r = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  const char* v = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  return std::string(r ? r : "?") + ", OpenGL " + (v ? v : "?");
}

void GlScene::set_mesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                       const Eigen::MatrixXd& uv) {
  n_vertices_ = V.rows();
  n_indices_ = F.rows() * 3;
  glBindVertexArray(vao_);
  const Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> Vf = V.leftCols(3).cast<float>();
  upload(vbo_rest_, Vf.data(), sizeof(float) * static_cast<std::size_t>(Vf.size()));
  float_attribute(0, vbo_rest_, 3, 3, 0);
  upload(vbo_posed_, Vf.data(), sizeof(float) * static_cast<std::size_t>(Vf.size()));
  float_attribute(1, vbo_posed_, 3, 3, 0);
  Eigen::Matrix<float, Eigen::Dynamic, 2, Eigen::RowMajor> UVf = Eigen::MatrixXf::Zero(V.rows(), 2);
  if (uv.rows() == V.rows()) UVf = uv.cast<float>();
  upload(vbo_uv_, UVf.data(), sizeof(float) * static_cast<std::size_t>(UVf.size()));
  float_attribute(2, vbo_uv_, 2, 2, 0);
  set_triangles(F);
  set_scalar(Eigen::VectorXf::Zero(V.rows()));
  set_colours(Eigen::MatrixXf::Zero(V.rows(), 3));
  clear_influences();
  glBindVertexArray(0);
}

void GlScene::set_triangles(const Eigen::MatrixXi& F) {
  if (F.rows() * 3 != n_indices_) throw std::logic_error("GlScene::set_triangles: wrong count");
  const Eigen::Matrix<std::uint32_t, Eigen::Dynamic, 3, Eigen::RowMajor> Fu =
      F.cast<std::uint32_t>();
  glBindVertexArray(vao_);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ibo_);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(sizeof(std::uint32_t) * Fu.size()),
               Fu.data(), GL_STATIC_DRAW);
  glBindVertexArray(0);
}

void GlScene::set_influences(const FixedInfluences<float>& I) {
  if (I.k != kGpuInfluences || I.rows() != n_vertices_)
    throw std::logic_error("GlScene::set_influences: wrong layout");
  glBindVertexArray(vao_);
  std::vector<std::int32_t> J(I.J.begin(), I.J.end());
  upload(vbo_j_, J.data(), sizeof(std::int32_t) * J.size());
  for (GLuint loc : {3u, 4u}) {
    glEnableVertexAttribArray(loc);
    glVertexAttribIPointer(loc, 4, GL_INT, kGpuInfluences * 4,
                           reinterpret_cast<const void*>(static_cast<std::size_t>(loc - 3) * 16));
  }
  upload(vbo_w_, I.W.data(), sizeof(float) * I.W.size());
  float_attribute(5, vbo_w_, 4, kGpuInfluences, 0);
  float_attribute(6, vbo_w_, 4, kGpuInfluences, 4);
  has_influences_ = true;
  glBindVertexArray(0);
}

void GlScene::clear_influences() {
  glBindVertexArray(vao_);
  for (GLuint loc : {3u, 4u, 5u, 6u}) glDisableVertexAttribArray(loc);
  glVertexAttribI4i(3, 0, 0, 0, 0);
  glVertexAttribI4i(4, 0, 0, 0, 0);
  glVertexAttrib4f(5, 1, 0, 0, 0);
  glVertexAttrib4f(6, 0, 0, 0, 0);
  has_influences_ = false;
  glBindVertexArray(0);
}

void GlScene::set_scalar(const Eigen::VectorXf& s) {
  glBindVertexArray(vao_);
  upload(vbo_s_, s.data(), sizeof(float) * static_cast<std::size_t>(s.size()));
  float_attribute(7, vbo_s_, 1, 1, 0);
  glBindVertexArray(0);
}

void GlScene::set_colours(const Eigen::MatrixXf& rgb) {
  const Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> c = rgb;
  glBindVertexArray(vao_);
  upload(vbo_c_, c.data(), sizeof(float) * static_cast<std::size_t>(c.size()));
  float_attribute(8, vbo_c_, 3, 3, 0);
  glBindVertexArray(0);
}

void GlScene::set_positions(const float* xyz, Eigen::Index n) {
  glBindBuffer(GL_ARRAY_BUFFER, vbo_posed_);
  glBufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(sizeof(float) * 3 * n), xyz);
}

void GlScene::set_texture(const std::vector<std::uint8_t>& rgba, int width, int height) {
  glBindTexture(GL_TEXTURE_2D, picture_tex_);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, width, height, 0, GL_RGBA, GL_UNSIGNED_BYTE,
               rgba.data());
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  has_texture_ = true;
}

void GlScene::clear_texture() {
  has_texture_ = false;
}

void GlScene::set_pose(const Pose& T) {
  std::vector<float> texels(T.size() * kTexelsPerHandle * 4);
  for (std::size_t j = 0; j < T.size(); ++j) {
    float* t = &texels[j * kTexelsPerHandle * 4];
    const Eigen::Matrix4d M = T[j].matrix();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) t[4 * r + c] = static_cast<float>(M(r, c));
    // The rigid part as a unit dual quaternion: q0 the rotation of the linear part's
    // polar factor (the linear part itself when rigid), qe = 1/2 (0, t) q0.
    Eigen::Quaterniond q0(Eigen::Matrix3d(T[j].rotation()));
    q0.normalize();
    const Eigen::Vector3d tr = T[j].translation();
    const Eigen::Quaterniond tq(0.0, tr.x(), tr.y(), tr.z());
    const Eigen::Quaterniond qe = tq * q0;
    const double q[8] = {q0.x(),       q0.y(),       q0.z(),       q0.w(),
                         0.5 * qe.x(), 0.5 * qe.y(), 0.5 * qe.z(), 0.5 * qe.w()};
    for (int k = 0; k < 8; ++k) t[12 + k] = static_cast<float>(q[k]);
  }
  glBindBuffer(GL_TEXTURE_BUFFER, tbo_);
  glBufferData(GL_TEXTURE_BUFFER, static_cast<GLsizeiptr>(sizeof(float) * texels.size()),
               texels.data(), GL_DYNAMIC_DRAW);
  glBindTexture(GL_TEXTURE_BUFFER, tbo_tex_);
  glTexBuffer(GL_TEXTURE_BUFFER, GL_RGBA32F, tbo_);
  n_handles_ = static_cast<int>(T.size());
}

void GlScene::draw(const DrawParams& p) {
  if (n_indices_ == 0) return;
  glUseProgram(program_);
  glUniformMatrix4fv(glGetUniformLocation(program_, "u_mvp"), 1, GL_FALSE, p.mvp.data());
  int mode = 0;
  if (p.posed) mode = !p.gpu ? 1 : (has_influences_ ? (p.skinning == Skinning::dqs ? 3 : 2) : 0);
  glUniform1i(glGetUniformLocation(program_, "u_mode"), mode);
  glUniform1i(glGetUniformLocation(program_, "u_colour"), static_cast<int>(p.colour));
  glUniform1i(glGetUniformLocation(program_, "u_textured"), p.textured && has_texture_);
  glUniform1i(glGetUniformLocation(program_, "u_shaded"), p.shaded);
  glUniform3f(glGetUniformLocation(program_, "u_base"), p.base_colour.x(), p.base_colour.y(),
              p.base_colour.z());
  // Headlight: the view direction, from the inverse of the projection.
  const Eigen::Vector3f light = p.mvp.block<1, 3>(2, 0).transpose().normalized();
  glUniform3f(glGetUniformLocation(program_, "u_light"), light.x(), light.y(), light.z());
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_BUFFER, tbo_tex_);
  glUniform1i(glGetUniformLocation(program_, "u_T"), 0);
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_2D, picture_tex_);
  glUniform1i(glGetUniformLocation(program_, "u_picture"), 1);
  glActiveTexture(GL_TEXTURE2);
  glBindTexture(GL_TEXTURE_2D, colormap_tex_);
  glUniform1i(glGetUniformLocation(program_, "u_colormap"), 2);
  glActiveTexture(GL_TEXTURE0);
  glBindVertexArray(vao_);
  glUniform1i(glGetUniformLocation(program_, "u_wire"), 0);
  glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(n_indices_), GL_UNSIGNED_INT, nullptr);
  if (p.wireframe) {
    glUniform1i(glGetUniformLocation(program_, "u_wire"), 1);
    glPolygonMode(GL_FRONT_AND_BACK, GL_LINE);
    glEnable(GL_POLYGON_OFFSET_LINE);
    glPolygonOffset(-1.0f, -1.0f);
    glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(n_indices_), GL_UNSIGNED_INT, nullptr);
    glDisable(GL_POLYGON_OFFSET_LINE);
    glPolygonMode(GL_FRONT_AND_BACK, GL_FILL);
  }
  glBindVertexArray(0);
  glUseProgram(0);
}

void GlScene::draw_picture_quad(const Eigen::Matrix4f& mvp, float x0, float y0, float x1,
                                float y1) {
  if (!has_texture_) return;
  const float q[] = {x0, y0, 0, 0, x1, y0, 1, 0, x1, y1, 1, 1,
                     x0, y0, 0, 0, x1, y1, 1, 1, x0, y1, 0, 1};
  glBindVertexArray(quad_vao_);
  upload(quad_vbo_, q, sizeof q);
  float_attribute(0, quad_vbo_, 4, 4, 0);
  glUseProgram(quad_program_);
  glUniformMatrix4fv(glGetUniformLocation(quad_program_, "u_mvp"), 1, GL_FALSE, mvp.data());
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_2D, picture_tex_);
  glUniform1i(glGetUniformLocation(quad_program_, "u_picture"), 1);
  glActiveTexture(GL_TEXTURE0);
  glDrawArrays(GL_TRIANGLES, 0, 6);
  glBindVertexArray(0);
  glUseProgram(0);
}

std::vector<std::uint8_t> read_pixels(int x, int y, int width, int height) {
  std::vector<std::uint8_t> px(static_cast<std::size_t>(width) * height * 3);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadBuffer(GL_BACK);
  glReadPixels(x, y, width, height, GL_RGB, GL_UNSIGNED_BYTE, px.data());
  // GL's rows run bottom-up.
  std::vector<std::uint8_t> flipped(px.size());
  const std::size_t row = static_cast<std::size_t>(width) * 3;
  for (int r = 0; r < height; ++r)
    std::copy_n(&px[static_cast<std::size_t>(height - 1 - r) * row], row, &flipped[r * row]);
  return flipped;
}

}  // namespace bbw::view
