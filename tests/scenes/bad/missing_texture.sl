// A shader whose texture file does not exist.
color missing_texture()
{
    return texture("textures/no-such-texture.png", S, T) * max(dot(N, L), 0) / PI;
}
