pub struct Texture; pub struct TextureError;
