// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "gl_objects.h"

#include <string_view>

#include "shader_sources.h"

namespace timeslice::effects::gl_detail {

void deleteTexture(GLuint n)
{
	glDeleteTextures(1, &n);
}
void deleteBuffer(GLuint n)
{
	glDeleteBuffers(1, &n);
}
void deleteFramebuffer(GLuint n)
{
	glDeleteFramebuffers(1, &n);
}
void deleteRenderbuffer(GLuint n)
{
	glDeleteRenderbuffers(1, &n);
}
void deleteVertexArray(GLuint n)
{
	glDeleteVertexArrays(1, &n);
}
void deleteProgram(GLuint n)
{
	glDeleteProgram(n);
}
void deleteShader(GLuint n)
{
	glDeleteShader(n);
}

namespace {

std::string glErrorName(GLenum error)
{
	switch (error) {
	case GL_INVALID_ENUM:
		return "GL_INVALID_ENUM";
	case GL_INVALID_VALUE:
		return "GL_INVALID_VALUE";
	case GL_INVALID_OPERATION:
		return "GL_INVALID_OPERATION";
	case GL_INVALID_FRAMEBUFFER_OPERATION:
		return "GL_INVALID_FRAMEBUFFER_OPERATION";
	case GL_OUT_OF_MEMORY:
		return "GL_OUT_OF_MEMORY (the images, fields and meshes do not fit in GL memory)";
	default:
		return "GL error " + std::to_string(error);
	}
}

} // namespace

/// Collects every pending GL error; an empty result means none.
std::optional<core::Error> glFailure(const std::string &where)
{
	std::string errors;
	for (GLenum e = glGetError(); e != GL_NO_ERROR; e = glGetError())
		errors += (errors.empty() ? "" : ", ") + glErrorName(e);
	if (errors.empty())
		return std::nullopt;
	return core::Error { core::ErrorCode::IoError, "GL renderer: " + where + ": " + errors };
}

/// Compiles the embedded shader \p name with \p defines ("#define X 1\n"
/// lines) after its #version line.
core::Result<Shader> compileShader(GLenum type, const std::string &name, const std::string &defines)
{
	const std::string_view source = shaderSource(name);
	if (source.empty())
		return core::makeError(core::ErrorCode::InvalidData,
		                       "GL renderer: shader " + name +
		                               " is not embedded in this build");
	std::string text(source);
	// The directive, not a mention of it in a comment: at a line start.
	const std::size_t version = text.rfind("#version", 0) == 0 ? 0 : text.find("\n#version");
	const std::size_t lineEnd =
	        version == std::string::npos ? version : text.find('\n', version + 1);
	if (lineEnd == std::string::npos)
		return core::makeError(core::ErrorCode::InvalidData,
		                       "GL renderer: shader " + name + " has no #version line");
	text.insert(lineEnd + 1, defines);
	Shader shader(glCreateShader(type));
	const char *textData = text.data();
	const GLint length = GLint(text.size());
	glShaderSource(shader.get(), 1, &textData, &length);
	glCompileShader(shader.get());
	GLint ok = GL_FALSE;
	glGetShaderiv(shader.get(), GL_COMPILE_STATUS, &ok);
	if (!ok) {
		GLint logLength = 0;
		glGetShaderiv(shader.get(), GL_INFO_LOG_LENGTH, &logLength);
		std::string log(std::size_t(std::max(logLength, 1)), '\0');
		glGetShaderInfoLog(shader.get(), GLsizei(log.size()), nullptr, log.data());
		return core::makeError(core::ErrorCode::InvalidData,
		                       "GL renderer: shader " + name +
		                               " failed to compile: " + log.c_str());
	}
	return shader;
}

core::Result<Program> linkProgram(const std::string &vertex, const std::string &fragment,
                                  const std::string &fragmentDefines)
{
	auto vs = compileShader(GL_VERTEX_SHADER, vertex);
	if (!vs)
		return std::unexpected(vs.error());
	auto fs = compileShader(GL_FRAGMENT_SHADER, fragment, fragmentDefines);
	if (!fs)
		return std::unexpected(fs.error());
	Program program(glCreateProgram());
	glAttachShader(program.get(), vs->get());
	glAttachShader(program.get(), fs->get());
	glLinkProgram(program.get());
	GLint ok = GL_FALSE;
	glGetProgramiv(program.get(), GL_LINK_STATUS, &ok);
	glDetachShader(program.get(), vs->get());
	glDetachShader(program.get(), fs->get());
	if (!ok) {
		GLint logLength = 0;
		glGetProgramiv(program.get(), GL_INFO_LOG_LENGTH, &logLength);
		std::string log(std::size_t(std::max(logLength, 1)), '\0');
		glGetProgramInfoLog(program.get(), GLsizei(log.size()), nullptr, log.data());
		return core::makeError(core::ErrorCode::InvalidData,
		                       "GL renderer: program " + vertex + " + " + fragment +
		                               " failed to link: " + log.c_str());
	}
	return program;
}

Texture makeTexture(GLint internalFormat, cv::Size size, GLenum format, GLenum type,
                    const void *data, GLint filter)
{
	GLuint name = 0;
	glGenTextures(1, &name);
	glBindTexture(GL_TEXTURE_2D, name);
	glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, filter);
	glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, filter);
	glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
	glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
	glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, 0);
	glTexImage2D(GL_TEXTURE_2D, 0, internalFormat, size.width, size.height, 0, format, type,
	             data);
	return Texture(name);
}

/// A framebuffer with the 2-D textures \p colours as attachments 0, 1, ...
/// and \p depth.
Framebuffer makeFramebuffer(std::initializer_list<GLuint> colours, GLuint depth)
{
	GLuint name = 0;
	glGenFramebuffers(1, &name);
	glBindFramebuffer(GL_FRAMEBUFFER, name);
	std::vector<GLenum> buffers;
	for (GLuint texture : colours) {
		const GLenum attachment = GLenum(GL_COLOR_ATTACHMENT0 + buffers.size());
		glFramebufferTexture2D(GL_FRAMEBUFFER, attachment, GL_TEXTURE_2D, texture, 0);
		buffers.push_back(attachment);
	}
	if (depth)
		glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER,
		                          depth);
	glDrawBuffers(GLsizei(buffers.size()), buffers.data());
	return Framebuffer(name);
}

} // namespace timeslice::effects::gl_detail
